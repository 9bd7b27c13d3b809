"""RRT+Oracle success per split: verified episodes, planned at a node budget, judged by the oracle.

    python benchmarks/rrt_oracle_rates.py --count 200 --seed 2000 --nodes 500 --workers 2 --data data/calib

Episodes come from `langrrt maps` (verified feasible with 5,000 nodes, planner seed 0); the
evaluation uses another planner seed (1), so that it does not replay the verification's own tree.
Prints a table and writes JSON with `--json-out`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

SPLITS = ["train", "test-2", "test-56", "obstacles", "cuplid", "door", "seq-1", "seq-2", "seq-3"]


def _evaluate(args):
    path, nodes, seed = args
    import langrrt
    from langrrt.io import load_world

    ep, world = load_world(path)
    r = langrrt.plan(ep, "oracle", nodes=nodes, seed=seed, world=world)
    return bool(r.success), r.nodes / max(r.seconds, 1e-9)


def main(argv=None) -> int:
    from langrrt.episodes import episode_name, write_maps

    p = argparse.ArgumentParser()
    p.add_argument("--count", type=int, default=200)
    p.add_argument("--seed", type=int, default=2000)
    p.add_argument("--nodes", type=int, default=500)
    p.add_argument("--plan-seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--data", default="data/calib")
    p.add_argument("--splits", default=",".join(SPLITS))
    p.add_argument("--json-out")
    a = p.parse_args(argv)
    results = {}
    for split in a.splits.split(","):
        t0 = time.perf_counter()
        out = Path(a.data) / split
        write_maps(split, a.count, a.seed, out, progress=False, workers=a.workers)
        t_maps = time.perf_counter() - t0
        paths = [str(out / episode_name(split, a.seed, i)) for i in range(a.count)]
        with ProcessPoolExecutor(max_workers=a.workers) as pool:
            runs = list(pool.map(_evaluate, [(q, a.nodes, a.plan_seed) for q in paths]))
        rate = sum(s for s, _ in runs) / len(runs)
        results[split] = {"success_rate": round(rate, 3), "n": len(runs), "episode_seed": a.seed,
                          "plan_seed": a.plan_seed, "nodes": a.nodes,
                          "nodes_per_s": round(sum(v for _, v in runs) / len(runs)), "maps_seconds": round(t_maps, 1)}
        print(f"{split:10s} {rate:.3f}  (n={len(runs)}, {results[split]['nodes_per_s']} nodes/s, maps {t_maps:.0f} s)",
              flush=True)
    if a.json_out:
        Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json_out).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
