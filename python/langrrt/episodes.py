"""Writing episode files: one per (split, seed, index), atomically, resumable (DESIGN §4)."""

from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from .io import dumps, write_atomic
from .scenario import generate_episode


def episode_name(split: str, seed: int, index: int) -> str:
    return f"{split}-s{seed}-{index:05d}.json"


def make_episode(split: str, seed: int, index: int) -> dict:
    return generate_episode(split, seed, index)


def write_maps(split: str, count: int, seed: int, out: str | Path, progress: bool = True) -> tuple[int, int]:
    """Writes episodes 0..count-1 of (split, seed) into `out`, one file each, atomically.
    Files already there are kept (they are the same bytes), so an interrupted run resumes.
    Returns (written, kept)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = kept = 0
    for i in tqdm(range(count), desc=f"maps {split}", unit="map", disable=not progress, leave=False):
        path = out / episode_name(split, seed, i)
        if path.exists():
            kept += 1
            continue
        write_atomic(path, dumps(make_episode(split, seed, i)))
        written += 1
    return written, kept
