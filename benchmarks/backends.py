"""The same evaluation on the local process pool and on Ray (issue: scale): wall time of each on
this machine, and whether their JSON is identical (it must be: the tasks are seeded by episode).

    python benchmarks/backends.py --count 20 --workers 2

Each backend runs in a fresh process (`langrrt eval ... --json`), so Ray's start-up (a local
instance with --workers CPUs) is counted in its time, as a user sees it. Prints one line per
backend and the ratio; `--json-out FILE` keeps the figures.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time


def run(backend: str, args) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "langrrt", "eval", "--experiment", args.experiment, "--count", str(args.count),
           "--seed", str(args.seed), "--workers", str(args.workers), "--planners", args.planners,
           "--backend", backend, "--json"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"error: langrrt eval --backend {backend}: {r.stderr.strip().splitlines()[-1]}")
    return seconds, json.loads(r.stdout)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--experiment", default="concepts")
    p.add_argument("--count", type=int, default=20, help="episodes per column")
    p.add_argument("--seed", type=int, default=7100)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--planners", default="rnn,bow,ours,oracle")
    p.add_argument("--json-out")
    args = p.parse_args()
    local_s, local = run("local", args)
    ray_s, on_ray = run("ray", args)
    same = local == on_ray
    episodes = args.count * len(next(iter(local["results"].values())))
    print(f"{args.experiment}, {episodes} episodes x {len(args.planners.split(','))} planners, {args.workers} workers")
    print(f"local pool  {local_s:8.1f} s")
    print(f"ray         {ray_s:8.1f} s   x{ray_s / local_s:.2f} of the pool's time (its start-up included)")
    print(f"results identical: {same}")
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump({"experiment": args.experiment, "episodes": episodes, "planners": args.planners,
                       "workers": args.workers, "seed": args.seed, "local_s": round(local_s, 2),
                       "ray_s": round(ray_s, 2), "identical": same}, f, indent=1)
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
