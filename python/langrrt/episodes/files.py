"""Writing episode and demonstration files: one per (split, seed, index), atomically, resumable,
in parallel over a process pool (DESIGN §4)."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..io import dumps, write_atomic
from .verify import VERIFY_NODES, shortcut, verified_episode


def episode_name(split: str, seed: int, index: int) -> str:
    return f"{split}-s{seed}-{index:05d}.json"


def _write_episode(args) -> int:
    split, seed, index, out, verify_nodes = args
    ep, _ = verified_episode(split, seed, index, verify_nodes)
    write_atomic(Path(out) / episode_name(split, seed, index), dumps(ep))
    return ep.get("verified", {}).get("attempt", 0)


def _write_demo(args) -> int:
    split, seed, index, out, verify_nodes = args
    import langrrt

    ep, result = verified_episode(split, seed, index, verify_nodes)
    world = langrrt.World(ep["map"])
    moves, states = shortcut(world, ep["tree"], result.moves, np.random.default_rng([seed, index]))
    demo = {"version": 1, "episode": ep, "moves": [list(m) for m in moves],
            "states": [world.state_to_json(s) for s in states],
            "planned_moves": len(result.moves), "verified_after_shortening": True}
    write_atomic(Path(out) / episode_name(split, seed, index), dumps(demo))
    return len(moves)


def _run(task, split, count, seed, out, workers, verify_nodes, progress, what) -> tuple[int, int]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [i for i in range(count) if not (out / episode_name(split, seed, i)).exists()]
    kept = count - len(todo)
    jobs = [(split, seed, i, str(out), verify_nodes) for i in todo]
    bar = tqdm(total=len(jobs), desc=f"{what} {split}", unit=what[:-1], disable=not progress, leave=False)
    if workers <= 1:
        for j in jobs:
            task(j)
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for f in as_completed([pool.submit(task, j) for j in jobs]):
                f.result()
                bar.update()
    bar.close()
    return len(jobs), kept


def write_maps(split: str, count: int, seed: int, out: str | Path, progress: bool = True, workers: int = 1,
               verify_nodes: int = VERIFY_NODES) -> tuple[int, int]:
    """Writes episodes 0..count-1 of (split, seed) into `out`, one file each, atomically, each
    verified feasible by the expert within `verify_nodes` moves (0: not verified). Files already
    there are kept (they are the same bytes), so an interrupted run resumes. Returns (written, kept)."""
    return _run(_write_episode, split, count, seed, out, workers, verify_nodes, progress, "maps")


def write_demos(split: str, count: int, seed: int, out: str | Path, progress: bool = True, workers: int = 1,
                verify_nodes: int = VERIFY_NODES) -> tuple[int, int]:
    """Writes demonstrations: the verified episode, the expert's path shortened and re-verified,
    its moves and states. Observations are not stored: they are rendered from states on load."""
    if verify_nodes <= 0:
        raise ValueError("verify_nodes: demonstrations need an expert move budget > 0")
    return _run(_write_demo, split, count, seed, out, workers, verify_nodes, progress, "demos")


def default_workers() -> int:
    return max(1, min(8, os.cpu_count() or 1))
