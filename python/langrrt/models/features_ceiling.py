"""The features ceiling (issue: vision): a diagnostic network, never shipped, whose scene features
are each cell's exact attributes, so that its figures say how far the words, the head and the stop
go when the features hold the answer.

The scene CNN's output F (C_SCENE, G, G) is replaced by what the world says lies at each cell at
the frame's state: channel 0 "occupied", then a one-hot of the shape, one of the colour and one of
the size (`EXACT_CHANNELS`), set on the cells within 0.2 m of each visible object's outline (and
on each one's nearest cell), as the ceiling's referent masks are made (models.ceiling); the
remaining channels zero. Everything else is the network as trained: the words learn their maps
from command-path pairs alone, on these features (`langrrt train --features-ceiling`). The
attributes are read from the world, which no shipped model may: it runs only in Python (the export
refuses it). `scale` multiplies the features (the measurement that large features stall the
words: issue 43's "exact features x 30"); the network's feature_norm applies to them as to a CNN's.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from ..shapes import COLORS, SHAPES, SIZES
from .ceiling import NEAR_CELL
from .cnn import normalised
from .network import SceneNet
from .objects import radii_of
from .view import C_SCENE, GRID, SCENE_PPM, SCENE_SIZE, cell_world

#: The features' channels, in order: occupancy, then each shape, colour and size (the rest zero).
EXACT_CHANNELS: tuple[str, ...] = ("occupied",) + tuple(f"shape:{s}" for s in SHAPES) + \
    tuple(f"color:{c}" for c in COLORS) + tuple(f"size:{z}" for z in SIZES)
assert len(EXACT_CHANNELS) <= C_SCENE


def visible_objects(state, n: int) -> list[int]:
    """The objects drawn in the scene view at `state`: all but those inside a cup whose lid is on."""
    out = []
    for i in range(n):
        cup = state.inside_index(i)
        if cup is None or state.lid(cup) != "on":
            out.append(i)
    return out


class ExactFeatures:
    """Per map: each state's exact features (C_SCENE, G, G), from the objects' poses."""

    def __init__(self, world, scale: float = 1.0):
        specs = world.map_json()["objects"]
        self.cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
        self.radii = radii_of(specs)
        self.scale = float(scale)
        index = {name: k for k, name in enumerate(EXACT_CHANNELS)}
        #: per object, the channels it sets
        self.channels = [[0, index[f"shape:{o['shape']}"], index[f"color:{o['color']}"], index[f"size:{o['size']}"]]
                         for o in specs]

    def __call__(self, state) -> Tensor:
        out = np.zeros((C_SCENE, GRID * GRID), dtype=np.float32)
        poses = np.asarray(state.object_poses)
        for i in visible_objects(state, len(self.radii)):
            d = np.hypot(self.cells[:, 0] - poses[i, 0], self.cells[:, 1] - poses[i, 1])
            on = d <= self.radii[i] + NEAR_CELL
            on[int(np.argmin(d))] = True
            for c in self.channels[i]:
                out[c, on] = self.scale
        return torch.from_numpy(out).view(C_SCENE, GRID, GRID)


class FeaturesCeilingNet(SceneNet):
    """SceneNet whose scene features are each cell's exact attributes (a diagnostic model). Its CNN
    is built but never run (its weights stay as initialised)."""

    exact_features = True

    def __init__(self, *args, feature_scale: float = 1.0, **kw):
        super().__init__(*args, **kw)
        self.feature_scale = float(feature_scale)  #: what the exact features are multiplied by
        self._by_world: dict = {}

    def features_of(self, items) -> Tensor:
        """(len(items), C_SCENE, G, G): the exact features of (world, state) pairs."""
        out = []
        for world, state in items:
            f = self._by_world.get(id(world))
            if f is None or f[0] is not world:
                if len(self._by_world) > 4096:
                    self._by_world.clear()
                f = self._by_world[id(world)] = (world, ExactFeatures(world, self.feature_scale))
            out.append(f[1](state))
        return normalised(torch.stack(out), self.feature_norm)  # as a CNN's are, where it hands them on


__all__ = ["EXACT_CHANNELS", "ExactFeatures", "FeaturesCeilingNet", "visible_objects"]
