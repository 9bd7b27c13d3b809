"""Two `langrrt-plan` builds, paired: the same episodes planned by each in turn (A B A B ...),
the ratio of their planning times per episode, their start-up to the first node, and whether they
grew the same trees (the returned path and stop probability to the last bit).

    python benchmarks/plan_pair.py --a .venv/bin/langrrt-plan:export/default \\
        --b /tmp/old/build/langrrt-plan:/tmp/old-export --count 12 --rounds 2

Each side is BINARY:MODEL (a model or export folder that binary reads). A shared host's speed
drifts by tens of percent within minutes, so figures from two separate `langrrt bench` runs do not
compare; a ratio taken pair by pair does. Episodes: `--episodes DIR` (every *.json), or the
bench's plan episodes (`--count` of them, written to a temporary folder). Prints one line per
figure; `--json-out` writes them.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path


def _side(text: str) -> tuple[str, str]:
    binary, sep, model = text.partition(":")
    if not sep or not binary or not model:
        raise argparse.ArgumentTypeError(f"expected BINARY:MODEL, not {text!r}")
    if not Path(binary).is_file():
        raise argparse.ArgumentTypeError(f"{binary}: no such program")
    return binary, model


def _plan(side: tuple[str, str], episode: Path, nodes: int, seed: int) -> tuple[dict, float]:
    """One plan (langrrt bench's runner): its JSON result and the process's wall seconds; a plan
    that fails is named in one line, status 2."""
    from langrrt.evaluation.bench import plan_process

    binary, model = side
    try:
        result, wall, _ = plan_process(binary, ["--episode", str(episode), "--model", model, "--nodes", str(nodes),
                                                 "--seed", str(seed)])
    except RuntimeError as e:
        print(f"error: {str(e).strip().splitlines()[-1]}", file=sys.stderr)
        raise SystemExit(2) from None
    return result, wall


def pair(a, b, episodes: list[Path], nodes: int, seed: int, rounds: int, startup_runs: int) -> dict:
    times: dict = {"a": {}, "b": {}}
    same = 0
    for _ in range(rounds):
        for ep in episodes:
            ra, _ = _plan(a, ep, nodes, seed)
            rb, _ = _plan(b, ep, nodes, seed)
            times["a"].setdefault(ep, []).append(ra["seconds"])
            times["b"].setdefault(ep, []).append(rb["seconds"])
            same += ra["path"] == rb["path"] and ra["stop_prob"] == rb["stop_prob"]
    med = {k: {ep: statistics.median(v) for ep, v in t.items()} for k, t in times.items()}
    ratios = [med["a"][ep] / max(med["b"][ep], 1e-9) for ep in episodes]
    starts: dict = {"a": [], "b": []}
    for _ in range(startup_runs):
        starts["a"].append(_plan(a, episodes[0], 1, seed)[1])
        starts["b"].append(_plan(b, episodes[0], 1, seed)[1])
    return {"episodes": len(episodes), "rounds": rounds, "nodes": nodes,
            "plan_s_median": {k: round(statistics.median(v.values()), 4) for k, v in med.items()},
            "plan_s_max": {k: round(max(v.values()), 4) for k, v in med.items()},
            "plan_ratio_a_over_b": round(statistics.median(ratios), 3),
            "same_trees": f"{same} of {rounds * len(episodes)}",
            "startup_s": {k: round(statistics.median(v), 4) for k, v in starts.items()}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--a", type=_side, required=True, help="BINARY:MODEL, the build measured")
    p.add_argument("--b", type=_side, required=True, help="BINARY:MODEL, its baseline")
    p.add_argument("--episodes", type=Path, help="a folder of episode JSON (default: the bench's)")
    p.add_argument("--count", type=int, default=12, help="the bench's plan episodes when no --episodes")
    p.add_argument("--nodes", type=int, default=500)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rounds", type=int, default=2, help="plans of each episode by each side")
    p.add_argument("--startup-runs", type=int, default=5, help="one-node plans whose median is the start-up")
    p.add_argument("--json-out", type=Path)
    a = p.parse_args(argv)
    if min(a.count, a.nodes, a.rounds, a.startup_runs) < 1:
        p.error("--count, --nodes, --rounds and --startup-runs must be at least 1")
    with tempfile.TemporaryDirectory() as tmp:
        if a.episodes is not None:
            episodes = sorted(a.episodes.glob("*.json"))
            if not episodes:
                p.error(f"--episodes: {a.episodes}: no episode files (*.json)")
        else:
            from langrrt.evaluation.bench import PLAN_SEED, plan_episodes

            episodes = [Path(tmp) / f"test-s{PLAN_SEED}-{i:05d}.json" for i in range(a.count)]
            for path, ep in zip(episodes, plan_episodes(a.count)):
                path.write_text(json.dumps(ep))
        r = pair(a.a, a.b, episodes, a.nodes, a.seed, a.rounds, a.startup_runs)
    for key, value in r.items():
        print(f"{key}: {value}")
    if a.json_out is not None:  # (atomically: written beside, then renamed)
        part = a.json_out.with_name(a.json_out.name + ".part")
        part.write_text(json.dumps(r, indent=1) + "\n")
        part.replace(a.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
