"""Demonstrations from where the planner goes (issue: grounding; DAgger-style): the expert, with
the same command, started from states the current model reaches — its greedy rollout and the
nodes of its search tree — so that training sees the states the planner will be in, not only the
expert's own. The supervision stays (command, path) pairs with the expert as the demonstrator. A
command already done at such a state gives a demonstration of zero moves, whose one state
completes the clause: a stop example that is no demonstration's end.

`langrrt demos --from-model DIR` writes them, one file per (episode, state), beside nothing
else: train on the union of a folder of these and the plain demonstrations by listing both.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import torch

from .. import _core
from ..episodes.expert import ExpertFailed, solve
from ..episodes.files import episode_name
from ..episodes.verify import VERIFY_NODES, shortcut, verified_episode
from ..io import dumps, write_atomic
from .guide import SceneModelGuide
from .rollout import greedy_rollout

TREE_NODES = 200  #: nodes of the search tree whose states are candidates


def map_at(world: _core.World, state) -> dict | None:
    """The world's map with `state` as its initial state, or None where a map cannot say it
    (something held, a lid off or a door open: the map format starts with none of these)."""
    js = world.state_to_json(state)
    if js["robot"]["holding"] is not None or js.get("door_open") or any(o["lid"] is not None for o in js["objects"]):
        return None
    m = copy.deepcopy(world.map_json())
    by_id = {o["id"]: o for o in js["objects"]}
    for o in m["objects"]:
        s = by_id[o["id"]]
        o["pose"], o["inside"] = s["pose"], s["inside"]
    m["robot"] = {"pose": js["robot"]["pose"], "opening": js["robot"]["opening"], "holding": None}
    try:
        again = _core.World(m)
    except _core.InputError:
        return None
    if again.state_to_json(again.initial_state()) != js:
        return None
    return m


class _Recorder(_core.Guide):
    """A guide that answers as `guide` does and keeps every node's state."""

    def __init__(self, guide):
        super().__init__()
        self.guide, self.states = guide, []
        self.needs_observation = guide.needs_observation

    def evaluate(self, queries):
        self.states.extend(q[4] for q in queries)
        return self.guide.evaluate(queries)


@torch.no_grad()
def model_states(net, episode: dict, world: _core.World, rng: np.random.Generator, per_source: int = 1,
                 nodes: int = TREE_NODES) -> list[tuple[str, object]]:
    """States the model reaches on `episode`: `per_source` drawn from its greedy rollout and as
    many from the nodes of a `nodes`-node tree it guides (the start state excluded)."""
    rollout = greedy_rollout(net, episode, world)["states"][1:]
    rec = _Recorder(SceneModelGuide(net, episode["tree"], world))
    _core.plan(world, episode["tree"], rec, nodes, int(rng.integers(1 << 30)), None, {}, budgets=[], record_nodes=False)
    tree = rec.states[1:]
    out = []
    for source, states in (("rollout", rollout), ("tree", tree)):
        if states:
            for k in rng.choice(len(states), min(per_source, len(states)), replace=False):
                out.append((source, states[int(k)]))
    return out


def demo_from(episode: dict, world: _core.World, state, seed: int, max_moves: int = VERIFY_NODES) -> dict | None:
    """The expert's demonstration of `episode`'s command from `state` (shortened and re-verified),
    zero moves if the command is done there already; None where the expert cannot start there or
    fails."""
    m = map_at(world, state)
    if m is None:
        return None
    ep = dict(episode, map=m)
    w = _core.World(m)
    if _core.Oracle(w, ep["tree"]).start(w.initial_state()).satisfied:
        moves, states = [], [w.initial_state()]
    else:
        try:
            result = solve(ep, w, seed=seed, max_moves=max_moves)
        except ExpertFailed:
            return None
        if not result.success:
            return None
        moves, states = shortcut(w, ep["tree"], result.moves, np.random.default_rng(seed))
    js = [w.state_to_json(s) for s in states]
    try:  # a state the loader refuses (objects the physics left a hair inside each other) spoils the file
        for s in js:
            w.state_from_json(s)
    except _core.InputError:
        return None
    return {"version": 1, "episode": ep, "moves": [list(mv) for mv in moves], "states": js,
            "planned_moves": len(moves), "verified_after_shortening": True}


def write_model_demos(model: str, split: str, count: int, seed: int, out: str | Path, per_source: int = 1,
                      progress: bool = True, workers: int = 1, backend: str = "local",
                      ray_address: str | None = None) -> tuple[int, int, int]:
    """For episodes 0..count-1 of (split, seed) (the episodes `langrrt demos` makes), the expert
    from up to `per_source` states of the model's rollout and of its tree each; files named
    <episode>-<source><k>.json, written atomically; an episode whose states were all tried is
    skipped (resume: a marker <episode>.done). One task an episode (langrrt.parallel: `workers`
    processes, or Ray), each process loading the model once. Returns (written, zero-move ones
    among them, states the expert could not start from or failed)."""
    from tqdm import tqdm

    from ..parallel import check_backend, run_tasks

    check_backend(backend)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [i for i in range(count) if not (out / (episode_name(split, seed, i)[:-len(".json")] + ".done")).exists()]
    totals = np.zeros(3, dtype=int)
    bar = tqdm(total=len(todo), desc=f"demos from {Path(model).name}", disable=not progress, leave=False)

    def done(k: int, result: tuple[list[tuple[str, bytes]], int, int]) -> None:
        files, zero, failed = result
        stem = episode_name(split, seed, todo[k])[:-len(".json")]
        for name, data in files:
            write_atomic(out / name, data)
        write_atomic(out / f"{stem}.done", b"")  # after its demonstrations: a rerun never loses one
        totals[:] += (len(files), zero, failed)
        bar.update()

    run_tasks(_episode_demos, [(str(model), split, seed, per_source, i) for i in todo], done, workers, backend,
              ray_address)
    bar.close()
    return int(totals[0]), int(totals[1]), int(totals[2])


def _episode_demos(args) -> tuple[list[tuple[str, bytes]], int, int]:
    """write_model_demos's task for one episode: its files' (name, bytes), how many of them have
    zero moves, and how many of its states the expert could not start from or failed."""
    from .loading import load_cached

    model, split, seed, per_source, index = args
    torch.set_num_threads(1)  # one core a task: the pool or Ray runs as many as there are
    net = load_cached(model)
    stem = episode_name(split, seed, index)[:-len(".json")]
    ep, _ = verified_episode(split, seed, index)
    world = _core.World(ep["map"])
    rng = np.random.default_rng([seed, index, 7])
    files, zero, failed = [], 0, 0
    for k, (source, state) in enumerate(model_states(net, ep, world, rng, per_source)):
        demo = demo_from(ep, world, state, seed=int(rng.integers(1 << 30)))
        if demo is None:
            failed += 1
        else:
            files.append((f"{stem}-{source}{k}.json", dumps(demo)))
            zero += not demo["moves"]
    return files, zero, failed


__all__ = ["demo_from", "map_at", "model_states", "write_model_demos"]
