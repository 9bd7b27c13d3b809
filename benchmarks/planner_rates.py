"""A planner's success per split: verified episodes, planned at a node budget, judged by the oracle.

    python benchmarks/planner_rates.py --count 200 --seed 2000 --nodes 500 --workers 2 --data data/calib
    python benchmarks/planner_rates.py --planner ours --splits test-2 --count 60 --seed 5000 --param stop_threshold=0.7

Episodes come from `langrrt maps` (verified by the expert); every plan uses planner seed 1.
Prints the success per split (RRT+Oracle by default; `--planner` any of langrrt.plan's, with
`--model`), how often the tree held a completing node, and, per split, per verb (a sentence's
verb; `seq` for several sentences); writes JSON with `--json-out`. `--param NAME=VALUE` sets a
planner tunable (step_size, gripper_toggle_probability, stop_threshold, ...) for every plan.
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
    path, nodes, seed, params, planner, model = args
    import langrrt
    from langrrt.io import load_world

    ep, world = load_world(path)
    r = langrrt.plan(ep, planner, nodes=nodes, seed=seed, world=world, model=model, **params)
    verbs = [c["verb"] for c in ep["referents"]["clauses"]]
    return (bool(r.success), r.nodes / max(r.seconds, 1e-9), verbs[0] if len(verbs) == 1 else "seq",
            r.first_success_nodes is not None)


def _param(text: str):
    name, _, value = text.partition("=")
    return name, value


def main(argv=None) -> int:
    from langrrt.episodes.files import episode_name, write_maps

    p = argparse.ArgumentParser()
    p.add_argument("--count", type=int, default=200)
    p.add_argument("--seed", type=int, default=2000)
    p.add_argument("--nodes", type=int, default=500)
    p.add_argument("--plan-seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--data", default="data/calib")
    p.add_argument("--splits", default=",".join(SPLITS))
    p.add_argument("--json-out")
    p.add_argument("--param", action="append", type=_param, default=[], help="planner tunable NAME=VALUE")
    p.add_argument("--planner", default="oracle", help="rrt, oracle, ours, bow, rnn")
    p.add_argument("--model", help="model folder for ours/bow/rnn (default: the shipped one)")
    a = p.parse_args(argv)
    params = dict(a.param)
    results = {}
    for split in a.splits.split(","):
        t0 = time.perf_counter()
        out = Path(a.data) / split
        write_maps(split, a.count, a.seed, out, progress=False, workers=a.workers)
        t_maps = time.perf_counter() - t0
        paths = [str(out / episode_name(split, a.seed, i)) for i in range(a.count)]
        with ProcessPoolExecutor(max_workers=a.workers) as pool:
            runs = list(pool.map(_evaluate, [(q, a.nodes, a.plan_seed, params, a.planner, a.model) for q in paths]))
        rate = sum(r[0] for r in runs) / len(runs)
        tree_rate = sum(r[3] for r in runs) / len(runs)
        per_verb = {}
        for ok, _, verb, _ in runs:
            v = per_verb.setdefault(verb, {"solved": 0, "n": 0})
            v["solved"] += ok
            v["n"] += 1
        results[split] = {"planner": a.planner, "model": a.model, "success_rate": round(rate, 3),
                          "tree_success_rate": round(tree_rate, 3), "n": len(runs), "episode_seed": a.seed,
                          "plan_seed": a.plan_seed, "nodes": a.nodes, "params": params,
                          "nodes_per_s": round(sum(r[1] for r in runs) / len(runs)), "maps_seconds": round(t_maps, 1),
                          "per_verb": dict(sorted(per_verb.items()))}
        verbs = "  ".join(f"{k} {v['solved']}/{v['n']}" for k, v in sorted(per_verb.items()))
        print(f"{split:10s} {rate:.3f}  tree {tree_rate:.3f}  (n={len(runs)}, {results[split]['nodes_per_s']} nodes/s, "
              f"maps {t_maps:.0f} s)"
              f"  {verbs}", flush=True)
    if a.json_out:
        Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json_out).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
