"""Writing episode and demonstration files: one per (split, seed, index), atomically, resumable,
in parallel over a process pool or Ray (DESIGN §4; langrrt.parallel)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..io import dumps, write_atomic
from .verify import VERIFY_NODES, shortcut, verified_episode


def episode_name(split: str, seed: int, index: int) -> str:
    return f"{split}-s{seed}-{index:05d}.json"


def _episode_bytes(args) -> bytes:
    split, seed, index, verify_nodes = args
    ep, _ = verified_episode(split, seed, index, verify_nodes)
    return dumps(ep)


def _demo_bytes(args) -> bytes:
    split, seed, index, verify_nodes = args
    import langrrt

    ep, result = verified_episode(split, seed, index, verify_nodes)
    world = langrrt.World(ep["map"])
    moves, states = shortcut(world, ep["tree"], result.moves, np.random.default_rng([seed, index]))
    demo = {"version": 1, "episode": ep, "moves": [list(m) for m in moves],
            "states": [world.state_to_json(s) for s in states],
            "planned_moves": len(result.moves), "verified_after_shortening": True}
    return dumps(demo)


def _run(task, split, count, seed, out, workers, verify_nodes, progress, what, backend, ray_address) -> tuple[int, int]:
    from ..parallel import check_backend, run_tasks

    check_backend(backend)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [i for i in range(count) if not (out / episode_name(split, seed, i)).exists()]
    bar = tqdm(total=len(todo), desc=f"{what} {split}", unit=what[:-1], disable=not progress, leave=False)

    def done(k: int, data: bytes) -> None:
        write_atomic(out / episode_name(split, seed, todo[k]), data)
        bar.update()

    run_tasks(task, [(split, seed, i, verify_nodes) for i in todo], done, workers, backend, ray_address)
    bar.close()
    return len(todo), count - len(todo)


def write_maps(split: str, count: int, seed: int, out: str | Path, progress: bool = True, workers: int = 1,
               verify_nodes: int = VERIFY_NODES, backend: str = "local", ray_address: str | None = None) -> tuple[int, int]:
    """Writes episodes 0..count-1 of (split, seed) into `out`, one file each, atomically, each
    verified feasible by the expert within `verify_nodes` moves (0: not verified). Files already
    there are kept (they are the same bytes), so an interrupted run resumes. `backend`: "local"
    (`workers` processes) or "ray" (langrrt.parallel). Returns (written, kept)."""
    return _run(_episode_bytes, split, count, seed, out, workers, verify_nodes, progress, "maps", backend, ray_address)


def write_demos(split: str, count: int, seed: int, out: str | Path, progress: bool = True, workers: int = 1,
                verify_nodes: int = VERIFY_NODES, backend: str = "local", ray_address: str | None = None) -> tuple[int, int]:
    """Writes demonstrations: the verified episode, the expert's path shortened and re-verified,
    its moves and states. Observations are not stored: they are rendered from states on load."""
    if verify_nodes <= 0:
        raise ValueError("verify_nodes: demonstrations need an expert move budget > 0")
    return _run(_demo_bytes, split, count, seed, out, workers, verify_nodes, progress, "demos", backend, ray_address)
