"""Which of the map's objects a word's attention map picks out (issue: grounding): the question a
command asks of a map is which object it means, so a map is scored against the map's objects,
with chance one in the objects (or the referents' share of them), not against a uniform map over
the whole view.

Per word of a clause, by its class:

- `patient_phrase` (the root of the verb's patient noun phrase) and `clause_root` (the verb)
  refer to the patient: the object the oracle resolves the patient phrase to;
- `noun`, `colour`, `size` refer to every object with the word's attribute;
- `relation` refers to what its phrase resolves to (the located object).

Each relation and preposition is also scored alone (`word:<word>`, summarised as `relation_words`):
a relation against what its phrase resolves to, a preposition (*towards*, *away from*: where push
and carry take the patient) against its landmark, what its object phrase resolves to.

A map's *accuracy* on a word: its peak cell lies nearest one of the referents (among the
objects in view: an object inside a cup is not drawn). Its *share*: its mass within `NEAR` of a
referent's outline over its mass within `NEAR` of any object's. Chance: the referents' share of
the objects. Referents are read for evaluation only; training never sees them.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ..language.lexicon import CLASSES
from ..language.tree import Node
from ..shapes import object_radius
from .basics import post_order

NEAR = 0.3  #: metres beyond an object's outline within which a cell counts as on it
WORD_CLASSES = ("patient_phrase", "clause_root", "noun", "colour", "size", "relation")
_ATTRIBUTE = {"noun": "shape", "colour": "color", "size": "size"}


def word_referents(world: _core.World, clause: Node, objects: list) -> list[dict]:
    """Per node of the clause in post-order: {class: set of object indices} for each word class
    the node belongs to (empty for a preposition). `objects`: the map's object specs."""
    oracle = _core.Oracle(world, str(clause))
    patient_np = clause.children[0] if clause.children else clause
    patient = set(oracle.resolve(str(patient_np)))
    kinds = {w: k for k, ws in CLASSES.items() for w in ws}
    out = []
    for node in post_order(clause):
        refs: dict[str, set] = {}
        if node is patient_np:
            refs["patient_phrase"] = patient
        if node is clause:
            refs["clause_root"] = patient
        kind = {"color": "colour"}.get(kinds.get(node.word, ""), kinds.get(node.word, ""))
        if kind in _ATTRIBUTE:
            field = _ATTRIBUTE[kind]
            refs[kind] = {i for i, o in enumerate(objects) if o[field] == node.word}
        elif kind == "relation":
            refs[kind] = refs[f"word:{node.word}"] = set(oracle.resolve(str(node)))
        elif kind == "preposition" and node.children:
            refs[f"word:{node.word}"] = set(oracle.resolve(str(node.children[0])))
        out.append(refs)
    return out


def visible(objects: list) -> list[int]:
    """The objects drawn in the scene view at the start: all but those inside a cup."""
    return [i for i, o in enumerate(objects) if o.get("inside") is None]


def score_map(probs: np.ndarray, cells: np.ndarray, poses: np.ndarray, radii: np.ndarray, candidates: list[int],
              referents: set) -> tuple[bool, float, float] | None:
    """(accuracy, share, chance) of one map (G*G,) over cells (G*G, 2) in world coordinates,
    objects at `poses` (n, >=2) with `radii` (n,); None if no candidate is a referent."""
    refs = [i for i in candidates if i in referents]
    if not refs:
        return None
    xy = poses[candidates, :2]
    peak = cells[int(np.argmax(probs))]
    nearest = candidates[int(np.argmin(np.hypot(xy[:, 0] - peak[0], xy[:, 1] - peak[1])))]
    d = np.hypot(cells[:, None, 0] - xy[None, :, 0], cells[:, None, 1] - xy[None, :, 1])  # (cells, candidates)
    on = d <= NEAR + radii[candidates][None, :]
    is_ref = np.array([i in referents for i in candidates])
    near_any, near_ref = on.any(1), on[:, is_ref].any(1)
    mass_any = float(probs[near_any].sum())
    share = float(probs[near_ref].sum()) / mass_any if mass_any > 0 else 0.0
    return nearest in referents, share, len(refs) / len(candidates)


def radii_of(objects: list) -> np.ndarray:
    return np.array([object_radius(o) for o in objects], dtype=np.float64)


class ObjectScores:
    """Accumulates `score_map` per word class; `summary()` is the diagnostics' three objects."""

    def __init__(self):
        self.rows: dict[str, list] = {k: [] for k in WORD_CLASSES}

    def add(self, refs: list[dict], maps: list[np.ndarray], cells: np.ndarray, poses: np.ndarray, radii: np.ndarray,
            candidates: list[int]) -> None:
        """One frame: per node, its referents (word_referents) and its map (G*G,)."""
        for node_refs, probs in zip(refs, maps):
            for kind, referents in node_refs.items():
                s = score_map(probs, cells, poses, radii, candidates, referents)
                if s is not None:
                    self.rows.setdefault(kind, []).append(s)

    def summary(self) -> dict:
        acc, share, chance, n = {}, {}, {}, {}
        words: dict[str, dict] = {}
        for kind, rows in self.rows.items():
            if rows:
                a, s, c = (np.array(v, dtype=float) for v in zip(*rows))
                fig = (round(a.mean(), 4), round(s.mean(), 4), round(c.mean(), 4))
                if kind.startswith("word:"):
                    words[kind[5:]] = {"accuracy": fig[0], "share": fig[1], "chance": fig[2], "n": len(rows)}
                    continue
                acc[kind], share[kind], chance[kind] = fig
                n[kind] = len(rows)
        return {"object_accuracy": acc, "object_share": share, "object_chance": chance, "object_frames": n,
                "relation_words": dict(sorted(words.items()))}


__all__ = ["NEAR", "ObjectScores", "WORD_CLASSES", "post_order", "radii_of", "score_map", "visible", "word_referents"]
