"""The ceiling (issue: driving): a diagnostic network, never shipped, whose words' maps are the
exact referent masks, so that its figures say how far the head and the stop can go when the maps
are perfect.

Every word's map is replaced by what the oracle resolves its phrase to (models.objects:
word_referents: the verb and the patient's phrase, its patient; a noun, colour or size, every
object with the attribute; a relation, what its phrase resolves to), spread evenly over the cells
within 0.2 m of those objects' outlines at the frame's state (at least each one's nearest cell);
a word with no referent (a preposition) gets the uniform map. The rest is the network as trained:
the words' GRUs read the scene features pooled under these maps and where the maps lie in the
robot's frame, the root's GRU feeds the proposal head, and the same recipe trains it
(`langrrt train --ceiling`). The referents are read from the oracle, which no shipped model may:
it runs only in Python (the export refuses it).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from .basics import Plan
from .network import SceneNet
from .objects import radii_of, word_referents
from .view import GRID, SCENE_PPM, SCENE_SIZE, cell_world

NEAR_CELL = 0.2  #: metres beyond an object's outline whose cells its mask covers (half a cell)
LOG_FLOOR = -27.6  #: the log of a cell off the mask (as the auxiliary loss clamps)


def clause_of(plan: Plan):
    """The clause a plan was compiled from (Plan.of's inverse)."""
    from ..language.tree import Node

    nodes: list = []
    for key, kids in zip(plan.keys, plan.children):
        nodes.append(Node(key.rsplit("/", 1)[0], tuple(nodes[k] for k in kids)))
    return nodes[-1]


def referent_masks(world, plan: Plan, state, referents: list[dict] | None = None) -> Tensor:
    """(words, G*G): each word's log-mask at `state`, in the plan's post-order."""
    specs = world.map_json()["objects"]
    if referents is None:
        referents = word_referents(world, clause_of(plan), specs)
    cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
    poses = np.asarray(state.object_poses)
    radii = radii_of(specs)
    out = np.full((plan.words, GRID * GRID), LOG_FLOOR, dtype=np.float32)
    for j, refs in enumerate(referents):
        objs = sorted(set().union(*refs.values())) if refs else []
        on = np.zeros(GRID * GRID, dtype=bool)
        for i in objs:
            d = np.hypot(cells[:, 0] - poses[i, 0], cells[:, 1] - poses[i, 1])
            on |= d <= radii[i] + NEAR_CELL
            on[int(np.argmin(d))] = True
        if not on.any():
            on[:] = True
        out[j, on] = -np.log(on.sum())
    return torch.from_numpy(out)


class CeilingNet(SceneNet):
    """SceneNet with every word's map the referent mask of its phrase (a diagnostic model)."""

    ceiling = True
    one_frame_path = False  # every call through the batched path, where the maps are replaced

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self._rows = None  # scene row -> (world, state), set by whoever lays out the features
        self._masks: dict = {}
        self._referents: dict = {}

    def bind_rows(self, rows) -> None:
        """What each scene row shows, for the current features: a sequence (or anything indexable)
        of (world, state)."""
        if rows is not self._rows:
            self._rows, self._masks = rows, {}

    def _mask(self, plan: Plan, row: int) -> Tensor:
        key = (plan, row)
        if key not in self._masks:
            world, state = self._rows[row]
            rkey = (id(world), plan)
            if rkey not in self._referents:
                self._referents[rkey] = (world, word_referents(world, clause_of(plan), world.map_json()["objects"]))
            self._masks[key] = referent_masks(world, plan, state, self._referents[rkey][1])
        return self._masks[key]

    def _context_maps(self, ctx, scene_features, rows, projections, h_all) -> Tensor:
        if self._rows is None:
            raise ValueError("ceiling: no scene rows bound (bind_rows) for its referent masks")
        return torch.cat([self._mask(p, s) for p, s in ctx.contexts])


__all__ = ["CeilingNet", "clause_of", "referent_masks"]
