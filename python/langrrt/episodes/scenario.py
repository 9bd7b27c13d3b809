"""Episodes built command first (DESIGN §4): sample a command, then a map around it.

The command's noun phrases are realised as objects (a colour or size the phrase leaves open is
drawn at random), placed so the relations hold; each clause's patient and destination are then
**unique** under the command, which the C++ oracle checks on the finished map. Distractors share
attributes with the referents (a ball of another colour beside the red ball, a second red ball on
the wrong side of the landmark), so colour, size and relations matter. Placement keeps what the
verb needs: room around what is pushed or carried, a destination far enough to move towards, a
lid on what is to be opened, the target outside beyond the door on the door split, the target
inside a lidded cup now and then on the cuplid split.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from .. import _core
from ..language.grammar import command_text, sample_command
from ..language.lexicon import COLORS, NOUNS, RELATIONS, SIZES, VERBS
from ..language.tree import Node
from ..shapes import SHAPES, shape_radius
from .maps import SPLITS, _r, _wrap, make_layout

_RELATION_AXIS = {"left_of": math.pi, "on_the_left_of": math.pi, "right_of": 0.0, "on_the_right_of": 0.0,
                  "above": math.pi / 2, "top_of": math.pi / 2, "below": -math.pi / 2, "bottom_of": -math.pi / 2}
_ORACLE = _core.oracle_constants()
_MAPS_PER_COMMAND = 10  #: maps drawn for one command before another command is drawn


@dataclass(frozen=True)
class EpisodeSplit:
    """What the commands and maps of a split look like."""

    maps: str  #: the map distribution (maps.SPLITS)
    concepts: tuple[int, int]  #: concepts per sentence
    sentences: int = 1  #: sentences per command
    target_outside: bool = False  #: the first patient lies outside, beyond the door
    target_in_cup: float = 0.0  #: chance a grab/carry/touch patient sits inside a lidded cup
    distractor_prob: float = 0.8  #: chance each referent gets a distractor sharing an attribute


EPISODE_SPLITS: dict[str, EpisodeSplit] = {
    "train": EpisodeSplit("train", (2, 4)),
    "test": EpisodeSplit("test", (2, 6)),
    "test-2": EpisodeSplit("test", (2, 2)),
    "test-56": EpisodeSplit("test", (5, 6)),
    "obstacles": EpisodeSplit("obstacles", (2, 6)),
    "cuplid": EpisodeSplit("cuplid", (2, 6), target_in_cup=0.6),
    "door": EpisodeSplit("door", (2, 6), target_outside=True),
    "seq-1": EpisodeSplit("test", (2, 4), sentences=1),
    "seq-2": EpisodeSplit("test", (2, 4), sentences=2),
    "seq-3": EpisodeSplit("test", (2, 3), sentences=3),
}


class _Retry(Exception):
    pass


class _Builder:
    def __init__(self, split: EpisodeSplit, rng: np.random.Generator):
        self.split, self.rng = split, rng
        self.dist = SPLITS[split.maps]
        lay = make_layout(self.dist, rng)
        if lay is None:
            raise _Retry
        self.lay = lay
        self.objects: list[dict] = []
        self.placed: dict[str, int] = {}  # noun phrase -> object index
        self.distractors: list[int] = []

    # -- objects ------------------------------------------------------------------------------
    def add(self, shape, color, size, pos, reserve=0.0, lid=None, inside=None) -> int:
        r = shape_radius(shape, size)
        self.lay.placer.take(pos[0], pos[1], r + reserve)
        obj = {"id": len(self.objects), "shape": shape, "color": color, "size": size,
               "pose": [_r(pos[0]), _r(pos[1]), _r(_wrap(self.rng.uniform(-math.pi, math.pi)))],
               "inside": inside, "lid": lid}
        if inside is not None:
            obj["pose"] = list(self.objects[inside]["pose"])
        self.objects.append(obj)
        return obj["id"]

    def spot(self, r, outside=False, near=None, angle=None, dist=None, reserve=0.0):
        """A free centre for a disc of radius r: anywhere inside (or outside) the room, or at a
        direction and distance from `near` (an object index)."""
        for _ in range(60):
            if near is None:
                p = self.lay.sample_outside(r + reserve, east_only=True) if outside else self.lay.sample_inside(r + reserve)
                if p is None:
                    raise _Retry
                return p
            c = self.objects[near]["pose"]
            a = angle() if callable(angle) else angle
            d = dist() if callable(dist) else dist
            x, y = c[0] + d * math.cos(a), c[1] + d * math.sin(a)
            # On the landmark's side of the walls: inside the room, unless the landmark is out
            # (the door split's target); a relation alone never puts an object outside.
            b = self.lay.room if self._in_room(near) else self.lay.bounds
            if not (b[0] + r < x < b[2] - r and b[1] + r < y < b[3] - r):
                continue
            if self.lay.placer.free(x, y, r + reserve):
                return x, y
        raise _Retry

    def _in_room(self, idx) -> bool:
        x, y = self.objects[idx]["pose"][:2]
        b = self.lay.room
        return b[0] < x < b[2] and b[1] < y < b[3]

    # -- noun phrases -------------------------------------------------------------------------
    def realise(self, nb: Node) -> dict:
        """Shape, colour and size of a phrase without relations (free attributes drawn)."""
        color = size = None
        node = nb
        while node.children:
            if node.word in COLORS:
                color = node.word
            elif node.word in SIZES:
                size = node.word
            node = node.children[0]
        return {"shape": node.word, "color": color or str(self.rng.choice(COLORS)),
                "size": size or str(self.rng.choice(("big", "small"))), "given_color": color, "given_size": size}

    def place_np(self, np_: Node, outside=False, reserve=0.0, far_from=None, role="") -> int:
        key = str(np_)
        if key in self.placed:
            return self.placed[key]
        if np_.word in RELATIONS:
            obj, landmark = np_.children
            li = self.place_np(landmark, outside=outside)
            spec = self.realise(obj)
            r, rl = shape_radius(spec["shape"], spec["size"]), self._radius(li)
            angle, dist = self._relation_geometry(np_.word, r, rl, holds=True)
            pos = self.spot(r, near=li, angle=angle, dist=dist, reserve=reserve)
            idx = self._add_spec(spec, pos, reserve, role)
            if self.rng.random() < 0.6:  # the same description on the wrong side of the landmark
                a2, d2 = self._relation_geometry(np_.word, r, rl, holds=False)
                try:
                    p2 = self.spot(r, near=li, angle=a2, dist=d2)
                    self.distractors.append(self._add_spec(spec, p2, 0.0, ""))
                except _Retry:
                    pass
        else:
            spec = self.realise(np_)
            r = shape_radius(spec["shape"], spec["size"])
            for _ in range(30):
                pos = self.spot(r, outside=outside, reserve=reserve)
                if far_from is None or math.dist(pos, self.objects[far_from]["pose"][:2]) > 0.9 + r + self._radius(far_from):
                    break
            else:
                raise _Retry
            idx = self._add_spec(spec, pos, reserve, role)
            if self.rng.random() < self.split.distractor_prob:
                self._distractor(spec)
        self.placed[key] = idx
        return idx

    def _add_spec(self, spec, pos, reserve, role) -> int:
        lid = None
        if role == "open" and spec["shape"] == "cup":
            lid = "on"
        if role in ("grab", "carry", "touch") and spec["shape"] not in ("cup", "house", "cart") \
                and spec["size"] == "small" and self.rng.random() < self.split.target_in_cup:
            cup = self.add("cup", str(self.rng.choice(COLORS)), "big", pos, reserve, lid="on")
            return self.add(spec["shape"], spec["color"], spec["size"], pos, inside=cup)
        return self.add(spec["shape"], spec["color"], spec["size"], pos, reserve, lid=lid)

    def _distractor(self, spec) -> None:
        """An object sharing an attribute with the referent but differing in one the phrase uses."""
        rng = self.rng
        options = []
        if spec["given_color"]:
            options += [("shape", spec["color"]), ("color", None)]
        if spec["given_size"]:
            options.append(("size", None))
        if not options:
            options.append(("shape", spec["color"]))
        kind, _ = options[int(rng.integers(len(options)))]
        shape, color, size = spec["shape"], spec["color"], spec["size"]
        if kind == "shape":
            shape = str(rng.choice([s for s in SHAPES if s != spec["shape"]]))
        elif kind == "color":
            color = str(rng.choice([c for c in COLORS if c != spec["color"]]))
        else:
            size = "big" if size == "small" else "small"
        r = shape_radius(shape, size)
        try:
            pos = self.spot(r)
        except _Retry:
            return
        self.distractors.append(self.add(shape, color, size, pos))

    def _radius(self, idx) -> float:
        o = self.objects[idx]
        return shape_radius(o["shape"], o["size"])

    def _relation_geometry(self, rel, r, rl, holds):
        rng = self.rng
        if rel == "near":
            if holds:
                return (lambda: rng.uniform(-math.pi, math.pi)), (lambda: rl + r + rng.uniform(0.08, 0.4))
            return (lambda: rng.uniform(-math.pi, math.pi)), (lambda: rl + r + rng.uniform(_ORACLE["near_distance"] + 0.3, 2.0))
        axis = _RELATION_AXIS[rel] + (0.0 if holds else math.pi)
        return (lambda: axis + rng.uniform(-0.45, 0.45)), (lambda: rl + r + rng.uniform(0.2, 1.2))

    # -- the episode ---------------------------------------------------------------------------
    def build(self, tree: Node):
        referents = []
        for k, clause in enumerate(tree.clauses):
            verb = clause.word
            moves = verb in ("push", "carry")
            outside = self.split.target_outside and k == 0
            patient = self.place_np(clause.children[0], outside=outside, reserve=0.35 if moves else 0.0, role=verb)
            dest = None
            if len(clause.children) > 1:
                dest = self.place_np(clause.children[1].children[0], far_from=patient)
                if dest == patient:
                    raise _Retry  # "push the block towards the block": one object, no destination
            referents.append({"verb": verb, "patient": patient, "destination": dest})
        # Fill up to the map's object count with objects that keep the referents unique.
        lo, hi = self.dist.objects
        target = max(len(self.objects), int(self.rng.integers(lo, hi + 1)))
        tries = 0
        while len(self.objects) < target and tries < 40:
            tries += 1
            shape = str(self.rng.choice(SHAPES))
            size = str(self.rng.choice(("big", "small")))
            try:
                pos = self.spot(shape_radius(shape, size))
            except _Retry:
                break
            self.add(shape, str(self.rng.choice(COLORS)), size, pos)
            if not self._unique(tree, referents):
                self.objects.pop()
                self.lay.placer.discs.pop()
        m = self.lay.to_map(self.objects)
        world = _core.World(m)
        if not self._unique(tree, referents, world):
            raise _Retry
        if _core.Oracle(world, str(tree)).start(world.initial_state()).satisfied:
            raise _Retry  # already done before the robot moves
        if self.split.target_outside:
            x1 = self.lay.room[2]
            if not self.objects[referents[0]["patient"]]["pose"][0] > x1:
                raise _Retry
        return m, referents

    def _unique(self, tree: Node, referents, world=None) -> bool:
        try:
            world = world or _core.World(self.lay.to_map(self.objects))
        except _core.InputError:
            return False
        oracle = _core.Oracle(world, str(tree))
        for clause, ref in zip(tree.clauses, referents):
            if oracle.resolve(str(clause.children[0])) != [ref["patient"]]:
                return False
            if ref["destination"] is not None and oracle.resolve(str(clause.children[1].children[0])) != [ref["destination"]]:
                return False
        return True


def clause_verbs(split: str, seed: int, index: int) -> tuple[str, ...]:
    """The verbs of episode `index`'s sentences. Verbs come in equal shares by design: clause k
    of a split (counting every sentence of every episode in order) takes its verb from a
    permutation of the seven verbs drawn for its block of seven clauses
    (default_rng([seed, k // 7, crc32(split), 7])), so each block holds each verb once. The
    verbs do not depend on the attempt: an episode the expert rejects is redrawn with its verbs."""
    n = EPISODE_SPLITS[split].sentences
    out = []
    for k in range(index * n, index * n + n):
        perm = np.random.default_rng([seed, k // len(VERBS), zlib.crc32(split.encode()), len(VERBS)]).permutation(len(VERBS))
        out.append(VERBS[int(perm[k % len(VERBS)])])
    return tuple(out)


def generate_episode(split: str, seed: int, index: int, attempt: int = 0) -> dict:
    """The episode (command and map) for (split, seed, index); its generator is
    numpy.random.default_rng([seed, index, crc32(split), attempt]), so splits of one seed differ
    and a rejected episode (see verify.py) is redrawn reproducibly with the next attempt. The
    sentences' verbs are `clause_verbs(split, seed, index)`."""
    if split not in EPISODE_SPLITS:
        raise ValueError(f"split: unknown split {split!r} (expected one of {', '.join(EPISODE_SPLITS)})")
    spec = EPISODE_SPLITS[split]
    verbs = clause_verbs(split, seed, index)
    rng = np.random.default_rng([seed, index, zlib.crc32(split.encode()), attempt])
    for _attempt in range(200):
        # A map is redrawn for the same command before the command is: otherwise the commands
        # that are harder to lay out (a push with room around it, a destination far away) would
        # be replaced by easier ones, and the verbs would no longer come in equal shares.
        if _attempt % _MAPS_PER_COMMAND == 0:
            tree = sample_command(rng, spec.concepts, spec.sentences, verbs)
        try:
            builder = _Builder(spec, rng)
            m, referents = builder.build(tree)
        except _Retry:
            continue
        ids = sorted({r[k] for r in referents for k in ("patient", "destination") if r[k] is not None})
        nps = sorted(set(builder.placed.values()))
        return {"version": 1, "split": split, "seed": seed, "index": index,
                "command": command_text(tree, rng), "tree": str(tree), "concepts": tree.concepts,
                "sentences": len(tree.clauses), "referents": {"clauses": referents, "ids": ids, "noun_phrases": nps},
                "distractors": sorted(builder.distractors), "map": m}
    raise RuntimeError(f"could not build a {split} episode for seed {seed}, index {index}")


__all__ = ["EPISODE_SPLITS", "EpisodeSplit", "clause_verbs", "generate_episode", "NOUNS"]
