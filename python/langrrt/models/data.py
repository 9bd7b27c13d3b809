"""Demonstrations as training tensors: observations re-rendered from the stored states by the C++
core (so training sees exactly what the planner will), moves normalised by the step bounds,
gripper classes, the clause each state works on, and the stop targets."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .. import _core
from ..language.tree import parse_sexpr
from .networks import Plan

_C = _core.constants()
MOVE_SCALE = np.array([_C["max_step"], _C["max_step"], _C["max_turn"]])
GRIPPER = {"keep": 0, "open": 1, "close": 2}


@dataclass
class Demo:
    tree: str
    plans: tuple  #: Plan per clause
    images: torch.Tensor  #: (T+1, 64, 64, 3) uint8
    proprio: torch.Tensor  #: (T+1, 2)
    moves: torch.Tensor  #: (T, 3) normalised to [-1, 1]
    grips: torch.Tensor  #: (T,) 0 keep, 1 open, 2 close
    clause: torch.Tensor  #: (T+1,) the clause each state works on
    stop: torch.Tensor  #: (T+1,) 1 where the state completes its clause
    # For the diagnostics only (evaluation reads them; training never does):
    verbs: tuple = ()  #: each clause's verb
    robot: torch.Tensor | None = None  #: (T+1, 3) the robot's pose at each state
    patient: torch.Tensor | None = None  #: (T+1, 3) x, y and radius of the patient of the clause each state works on

    @property
    def steps(self) -> int:
        return int(self.moves.shape[0])


def read_demo(path: str | Path):
    """(demonstration JSON, its episode, World, states): what every kind of demonstration loads."""
    d = json.loads(Path(path).read_text())
    ep = d["episode"]
    world = _core.World(ep["map"])
    return d, ep, world, [world.state_from_json(s) for s in d["states"]]


def clause_progress(world, tree: str, states) -> tuple[list[int], list[float]]:
    """Per state, the clause it works on, and 1 where it completes that clause (the oracle's)."""
    oracle = _core.Oracle(world, tree)
    p = oracle.start(states[0])
    clause, stop = [0], [1.0 if p.clause > 0 else 0.0]
    for s in states[1:]:
        before = p.clause
        p = oracle.advance(p, s)
        clause.append(before)
        stop.append(1.0 if p.clause > before else 0.0)
    return clause, stop


def patients(ep: dict, world, states, clause) -> np.ndarray:
    """(T+1, 3) x, y and radius of the patient of each state's clause, NaN without referents:
    for the diagnostics only (evaluation reads referents, training never does)."""
    out = np.full((len(states), 3), np.nan, dtype=np.float32)
    refs = ep.get("referents", {}).get("clauses", [])
    shapes = {t["name"]: t for t in _core.shape_table()}
    for i, s in enumerate(states):
        if clause[i] < len(refs):
            k = world.index_of(refs[clause[i]]["patient"])
            spec = ep["map"]["objects"][k]
            out[i] = [*s.object_poses[k][:2], shapes[spec["shape"]]["radius_" + spec["size"]]]
    return out


def load_demo(path: str | Path) -> Demo:
    d, ep, world, states = read_demo(path)
    clause, stop = clause_progress(world, ep["tree"], states)
    tree = parse_sexpr(ep["tree"])
    patient = patients(ep, world, states, clause)
    moves = np.array([m[:3] for m in d["moves"]], dtype=np.float64).reshape(-1, 3) / MOVE_SCALE
    return Demo(
        tree=ep["tree"], plans=tuple(Plan.of(c) for c in tree.clauses),
        images=torch.from_numpy(world.observe_batch(states)),
        proprio=torch.from_numpy(np.stack([world.proprio(s) for s in states])),
        moves=torch.from_numpy(moves.astype(np.float32)),
        grips=torch.tensor([GRIPPER[m[3]] for m in d["moves"]], dtype=torch.long),
        clause=torch.tensor(clause, dtype=torch.long), stop=torch.tensor(stop, dtype=torch.float32),
        verbs=tuple(c.word for c in tree.clauses),
        robot=torch.tensor([s.robot_pose for s in states], dtype=torch.float32), patient=torch.from_numpy(patient))


def load_demos(folder: str | Path, limit: int | None = None, progress: bool = False, loader=load_demo) -> list:
    """Every demonstration file of `folder` (the first `limit`), read by `loader`."""
    from tqdm import tqdm

    files = sorted(Path(folder).glob("*.json"))[:limit]
    if not files:
        raise FileNotFoundError(f"{folder}: no demonstration files (*.json)")
    return [loader(f) for f in tqdm(files, desc="demos", disable=not progress, leave=False)]
