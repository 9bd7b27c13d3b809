"""Demonstrations for the scene-view networks: states kept as C++ states, scene views rendered
per batch from them (25,000 a second in C++; storing 256 x 256 images for 6,099 demonstrations
would take gigabytes), each distinct arrangement of a batch rendered and run through the CNN once."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .. import _core
from ..language.tree import parse_sexpr
from ..shapes import object_radius
from .basics import GRIPPER, MOVE_SCALE, Plan
from .view import GRID, SCENE_PPM, SCENE_SIZE, cell_world, proprio_of

AUX_SIGMA = 0.3  #: metres: the spread of the auxiliary target around where the clause's segment ends
#: Verbs whose auxiliary target is their patient, not where their segment ends: where a leave ends
#: is anywhere far enough from the patient, so a map drawn there says nothing the stop can use.
PATIENT_TARGET_VERBS = frozenset({"leave"})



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
    """(T+1, 3) x, y and radius of the patient of each state's clause, NaN without referents: for
    the diagnostics, and the auxiliary target of the verbs in PATIENT_TARGET_VERBS (nothing else
    of training reads referents)."""
    out = np.full((len(states), 3), np.nan, dtype=np.float32)
    refs = ep.get("referents", {}).get("clauses", [])
    for i, s in enumerate(states):
        if clause[i] < len(refs):
            k = world.index_of(refs[clause[i]]["patient"])
            out[i] = [*s.object_poses[k][:2], object_radius(ep["map"]["objects"][k])]
    return out


def load_demos(folder: str | Path, limit: int | None = None, progress: bool = False, loader=None,
               accept=None) -> list:
    """Every demonstration file of `folder` (the first `limit`), read by `loader` (load_scene_demo);
    with `accept`, only those whose command's tree (a Node) it accepts, the first `limit` of them."""
    from tqdm import tqdm

    files = sorted(Path(folder).glob("*.json"))
    if not files:
        raise FileNotFoundError(f"{folder}: no demonstration files (*.json)")
    if accept is not None:
        files = [f for f in files if accept(parse_sexpr(json.loads(f.read_text())["episode"]["tree"]))]
    files = files[:limit]
    loader = loader or load_scene_demo
    return [loader(f) for f in tqdm(files, desc="demos", disable=not progress, leave=False)]


@dataclass
class SceneDemo:
    tree: str
    plans: tuple
    verbs: tuple
    world: object  #: the C++ World
    states: list  #: C++ states, T + 1
    moves: torch.Tensor  #: (T, 3) normalised
    grips: torch.Tensor  #: (T,)
    clause: torch.Tensor  #: (T+1,)
    stop: torch.Tensor  #: (T+1,)
    robot: torch.Tensor  #: (T+1, 3)
    proprio: torch.Tensor  #: (T+1, 2)
    scene: torch.Tensor  #: (T+1,) index of each state's arrangement in `scene_states`
    scene_states: list  #: one state per distinct arrangement
    cells: torch.Tensor  #: (G*G, 2) world position of the grid's cells
    centre: torch.Tensor  #: (2,) the scene view's centre in the world
    aux: torch.Tensor  #: (T+1, G*G) target distribution: where the state's clause segment ends (leave: its patient)
    patient: torch.Tensor  #: (T+1, 3) patient x, y, radius (diagnostics; leave's auxiliary target)

    @property
    def steps(self) -> int:
        return int(self.moves.shape[0])


def load_scene_demo(path: str | Path) -> SceneDemo:
    d, ep, world, states = read_demo(path)
    clause, stop = clause_progress(world, ep["tree"], states)
    tree = parse_sexpr(ep["tree"])
    keys, scene, scene_states = {}, [], []
    for s in states:
        k = s.scene_key()
        if k not in keys:
            keys[k] = len(scene_states)
            scene_states.append(s)
        scene.append(keys[k])
    centre = world.scene_centre(SCENE_SIZE, SCENE_PPM)
    cells = cell_world(centre, GRID)
    robot = np.array([s.robot_pose for s in states], dtype=np.float32)
    # Where each clause's segment ends (the first state completing it; the last state otherwise).
    ends = {}
    for i, (c, st) in enumerate(zip(clause, stop)):
        if st > 0 and c not in ends:
            ends[c] = i
    patient = patients(ep, world, states, clause)
    verbs = [c.word for c in tree.clauses]
    aux = np.zeros((len(states), GRID * GRID), dtype=np.float32)
    for i, c in enumerate(clause):
        e = robot[ends.get(c, len(states) - 1), :2]
        if c < len(verbs) and verbs[c] in PATIENT_TARGET_VERBS and not np.isnan(patient[i, 0]):
            e = patient[i, :2]
        w = np.exp(-0.5 * ((cells - e) ** 2).sum(1) / AUX_SIGMA ** 2)
        aux[i] = w / w.sum()
    moves = np.array([m[:3] for m in d["moves"]], dtype=np.float64).reshape(-1, 3) / MOVE_SCALE
    return SceneDemo(
        tree=ep["tree"], plans=tuple(Plan.of(c) for c in tree.clauses), verbs=tuple(c.word for c in tree.clauses),
        world=world, states=states, moves=torch.from_numpy(moves.astype(np.float32)),
        grips=torch.tensor([GRIPPER[m[3]] for m in d["moves"]], dtype=torch.long),
        clause=torch.tensor(clause, dtype=torch.long), stop=torch.tensor(stop, dtype=torch.float32),
        robot=torch.from_numpy(robot), proprio=torch.tensor([proprio_of(s) for s in states], dtype=torch.float32),
        scene=torch.tensor(scene, dtype=torch.long), scene_states=scene_states, cells=torch.from_numpy(cells),
        centre=torch.tensor(centre, dtype=torch.float32),
        aux=torch.from_numpy(aux), patient=torch.from_numpy(patient))


def load_scene_demos(folder: str | Path, limit: int | None = None, progress: bool = False,
                     accept=None) -> list[SceneDemo]:
    return load_demos(folder, limit, progress, loader=load_scene_demo, accept=accept)


def render_scenes(items) -> torch.Tensor:
    """(len(items), 256, 256, 3) uint8 scene views of (world, state) pairs."""
    return torch.from_numpy(np.stack([w.observe_scene(s, SCENE_SIZE, SCENE_PPM) for w, s in items]))
