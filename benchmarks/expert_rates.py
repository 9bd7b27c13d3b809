"""The expert: success per verb on unverified commands, verb shares of verified splits, and the
speed of verification by the expert against verification by RRT+Oracle.

    python benchmarks/expert_rates.py --count 210 --seed 55 --workers 2 --json-out out/expert.json

1. Success: attempt 0 of episodes 0..count-1 of each split (the command as first drawn, before
   any verification), solved by the expert (seed 0, its move budget), judged by the oracle on
   the path replayed through the physics; per verb (a sentence's verb; `seq` splits count each
   clause's verb, and an episode's success for each of them).
2. Balance: the verbs of the verified episodes 0..count-1 of every split (clauses), as shares.
3. Speed (one process, the same episodes): verified episodes per second when the filter is the
   expert, and when it is RRT+Oracle with 5,000 nodes stopping early (the filter before the
   expert), over the first `--speed-count` indices of test-2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

SUCCESS_SPLITS = ["test-2", "test-56", "cuplid", "door", "obstacles", "train", "seq-2"]
BALANCE_SPLITS = ["train", "test-2", "test-56", "obstacles", "cuplid", "door", "seq-1", "seq-2", "seq-3"]


def _attempt0(args):
    split, seed, index = args
    import langrrt
    from langrrt.episodes.expert import solve
    from langrrt.episodes.scenario import generate_episode

    ep = generate_episode(split, seed, index)
    world = langrrt.World(ep["map"])
    r = solve(ep, world)
    ok = r.success and langrrt._core.Oracle(world, ep["tree"]).judge(r.states)["satisfied"]
    return [c["verb"] for c in ep["referents"]["clauses"]], bool(ok), r.reason


def _verified_verbs(args):
    split, seed, index = args
    from langrrt.episodes.verify import verified_episode

    ep, _ = verified_episode(split, seed, index)
    return [c["verb"] for c in ep["referents"]["clauses"]], ep["verified"]["attempt"]


def _rrt_verified(split, seed, index, nodes=5000):
    """The old filter: the first attempt RRT+Oracle carries out in `nodes` nodes."""
    import langrrt
    from langrrt.episodes.scenario import generate_episode

    for attempt in range(200):
        ep = generate_episode(split, seed, index, attempt)
        if langrrt.plan(ep, "oracle", nodes=nodes, seed=0, stop_early=True).success:
            return ep
    raise RuntimeError("no feasible attempt")


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--count", type=int, default=210)
    p.add_argument("--seed", type=int, default=55)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--speed-count", type=int, default=40)
    p.add_argument("--json-out")
    a = p.parse_args(argv)
    out = {"count": a.count, "seed": a.seed, "success": {}, "balance": {}}

    print(f"expert success on attempt 0 (unverified), episodes 0..{a.count - 1}, seed {a.seed}")
    with ProcessPoolExecutor(max_workers=a.workers) as pool:
        for split in SUCCESS_SPLITS:
            runs = list(pool.map(_attempt0, [(split, a.seed, i) for i in range(a.count)]))
            per = {}
            for verbs, ok, _ in runs:
                for v in verbs:
                    d = per.setdefault(v, {"solved": 0, "n": 0})
                    d["solved"] += ok
                    d["n"] += 1
            total = sum(ok for _, ok, _ in runs) / len(runs)
            out["success"][split] = {"episodes": len(runs), "success_rate": round(total, 3),
                                     "per_verb": dict(sorted(per.items()))}
            print(f"  {split:9s} {total:.3f}  " + "  ".join(f"{v} {d['solved']}/{d['n']}" for v, d in sorted(per.items())),
                  flush=True)

        print(f"verb shares of verified episodes 0..{a.count - 1}, seed {a.seed}")
        for split in BALANCE_SPLITS:
            runs = list(pool.map(_verified_verbs, [(split, a.seed, i) for i in range(a.count)]))
            counts = {}
            for verbs, _ in runs:
                for v in verbs:
                    counts[v] = counts.get(v, 0) + 1
            n = sum(counts.values())
            out["balance"][split] = {"clauses": n, "counts": dict(sorted(counts.items())),
                                     "mean_attempt": round(sum(t for _, t in runs) / len(runs), 3)}
            print(f"  {split:9s} n={n}  " + "  ".join(f"{v} {c} ({c / n:.3f})" for v, c in sorted(counts.items())),
                  flush=True)

    from langrrt.episodes.verify import verified_episode

    t0 = time.perf_counter()
    for i in range(a.speed_count):
        verified_episode("test-2", a.seed, i)
    t_expert = time.perf_counter() - t0
    t0 = time.perf_counter()
    for i in range(a.speed_count):
        _rrt_verified("test-2", a.seed, i)
    t_rrt = time.perf_counter() - t0
    e_rate, r_rate = a.speed_count / t_expert, a.speed_count / t_rrt
    out["speed"] = {"episodes": a.speed_count, "split": "test-2", "expert_episodes_per_s": round(e_rate, 1),
                    "rrt_oracle_episodes_per_s": round(r_rate, 1), "ratio": round(e_rate / r_rate, 2)}
    print(f"verification speed, test-2, {a.speed_count} episodes, one process: expert {e_rate:.1f} episodes/s, "
          f"RRT+Oracle (5,000 nodes) {r_rate:.1f} episodes/s: {e_rate / r_rate:.1f}x")
    if a.json_out:
        Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json_out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
