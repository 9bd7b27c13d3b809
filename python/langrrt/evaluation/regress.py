"""The scripted regression suite (`make regress`, `make regress-bless`; `make test` runs it).

A fixed set of episodes under tests/regression/episodes (every verb, seq, each generalisation
split; each file the whole episode with the nodes and seed it is planned with), and golden outcomes
in tests/regression/golden.json for each planner: plain RRT, RRT+Oracle, the Python guide with the
default model, and `langrrt-plan` with its export. An outcome is the oracle's verdict, the node
count, the returned path's moves and length, a hash of the path rounded to 1e-6 m, and the chosen
node's stop probability.

The network's last bits depend on which vector kernels libtorch, oneDNN and MKL pick for the CPU,
so the suite runs them pinned to AVX2 (ATEN_CPU_CAPABILITY, ONEDNN_MAX_CPU_ISA, MKL_CBWR) and one
thread: the goldens then hold on any x86-64 machine with AVX2, not only on the one that wrote them.

    python -m langrrt.evaluation.regress            # compare; a table of what changed; exit 1 on any change
    python -m langrrt.evaluation.regress --bless    # rewrite the goldens; the same table shows what moved
    python -m langrrt.evaluation.regress --select   # (re)write the episode files (seeds below)
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SUITE = ROOT / "tests" / "regression"
PLANNERS = ("rrt", "oracle", "python", "langrrt-plan")
FIELDS = ("success", "nodes", "path_moves", "path_length_m", "path_sha", "stop_prob")
#: Numerics pinned so that goldens hold across machines (see the module's comment).
PINNED_ENV = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2", "MKL_CBWR": "AVX2",
              "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
NODES = 300  #: tree size of every plan in the suite
#: (name, split, episode seed, index): one per verb, long clauses, seq, the generalisation splits.
SELECTION = [
    ("approach", "test", 101, "approach"), ("touch", "test", 101, "touch"), ("leave", "test", 101, "leave"),
    ("push", "test", 101, "push"), ("carry", "test", 101, "carry"), ("grab", "test", 101, "grab"),
    ("open", "test", 101, "open"), ("push-dest", "test", 102, "push"), ("carry-dest", "test", 102, "carry"),
    ("long-clause", "test-56", 101, None), ("long-clause-2", "test-56", 102, None),
    ("seq-2", "seq-2", 101, None), ("seq-3", "seq-3", 101, None),
    ("obstacles", "obstacles", 101, None), ("obstacles-2", "obstacles", 102, None),
    ("cuplid", "cuplid", 101, None), ("cuplid-2", "cuplid", 102, None),
    ("door", "door", 101, None), ("door-2", "door", 102, None), ("two-concepts", "test-2", 101, None),
]


def select_episodes() -> list[Path]:
    """Writes the suite's episode files: for each entry the first episode of its split and seed
    (whose verb is the one named, where one is) that has a command."""
    from ..episodes.scenario import generate_episode

    folder = SUITE / "episodes"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, split, seed, verb in SELECTION:
        for index in range(200):
            ep = generate_episode(split, seed, index)
            if verb is None or ep["tree"].split()[0].strip("(") == verb:
                break
        ep["regress"] = {"split": split, "seed": seed, "index": index, "nodes": NODES, "plan_seed": 0}
        path = folder / f"{name}.json"
        path.write_text(json.dumps(ep, sort_keys=True) + "\n")
        written.append(path)
    return written


def outcome(result: dict) -> dict:
    """The golden fields of a `langrrt plan --json`-shaped result."""
    path = [[round(v, 6) for v in p] for p in result["path"]]
    from ..planning.plan import path_length

    length = path_length(result["path"])
    return {"success": result["success"], "nodes": result["nodes"], "path_moves": len(result["moves"]),
            "path_length_m": round(length, 6),
            "path_sha": hashlib.sha256(json.dumps(path).encode()).hexdigest()[:16],
            "stop_prob": round(float(result["stop_prob"]), 6)}


def _plan_exe() -> str:
    exe = Path(sys.executable).with_name("langrrt-plan")
    if not exe.exists():
        raise SystemExit("error: langrrt-plan is not built (make setup)")
    return str(exe)


def run_suite(names: list[str] | None = None, planners: tuple = PLANNERS) -> dict:
    """{episode: {planner: outcome}} for the suite's episodes (or those `names`)."""
    import torch

    from .. import _core
    from ..planning.export import export_dir, fresh_export
    from ..planning.plan import default_model, plan

    torch.set_num_threads(1)
    model = default_model("ours")
    export = fresh_export(model)
    if "langrrt-plan" in planners and export is None:
        raise SystemExit(f"error: no export of the default model at {export_dir(model)} (make setup writes it)")
    files = sorted((SUITE / "episodes").glob("*.json"))
    if names:
        files = [f for f in files if f.stem in names]
        if not files:
            raise SystemExit(f"error: no regression episode named {', '.join(names)}")
    out = {}
    for f in files:
        ep = json.loads(f.read_text())
        nodes, seed = ep["regress"]["nodes"], ep["regress"]["plan_seed"]
        world = _core.World(ep["map"])
        row = {}
        for p in planners:
            if p == "langrrt-plan":
                r = subprocess.run([_plan_exe(), "--episode", str(f), "--model", str(export), "--nodes", str(nodes),
                                    "--seed", str(seed), "--json"], capture_output=True, text=True, env=os.environ)
                if r.returncode != 0:
                    raise SystemExit(f"error: langrrt-plan on {f.name}: {r.stderr.strip()}")
                row[p] = outcome(json.loads(r.stdout))
            else:
                name, kw = ("ours", {"guide_path": "python"}) if p == "python" else (p, {})
                res = plan(ep, name, nodes=nodes, seed=seed, world=world, **kw)
                row[p] = outcome({"success": res.success, "nodes": res.nodes, "path": res.path, "moves": res.moves,
                                  "stop_prob": res.stop_prob})
        out[f.stem] = row
    return out


def changes(golden: dict, now: dict) -> list[tuple[str, str, str, object, object]]:
    """(episode, planner, field, golden, now) for every outcome that moved."""
    diff = []
    for ep in sorted(set(golden) | set(now)):
        g, n = golden.get(ep, {}), now.get(ep, {})
        for p in sorted(set(g) | set(n)):
            if p not in n and ep in now:
                continue  # not run this time (--planners)
            gf, nf = g.get(p, {}), n.get(p, {})
            for field in FIELDS:
                if gf.get(field) != nf.get(field):
                    diff.append((ep, p, field, gf.get(field, "(none)"), nf.get(field, "(none)")))
    return diff


def format_table(now: dict) -> str:
    lines = [f"{'episode':<16}" + "".join(f"{p:>22}" for p in PLANNERS)]
    for ep, row in sorted(now.items()):
        cells = []
        for p in PLANNERS:
            o = row.get(p)
            cells.append(f"{'-':>22}" if o is None else f"{('ok' if o['success'] else 'fail'):>6} {o['nodes']:>4} n {o['path_moves']:>3} mv {o['stop_prob']:.2f}")
        lines.append(f"{ep:<16}" + "".join(f"{c:>22}" for c in cells))
    return "\n".join(lines)


def format_changes(diff) -> str:
    if not diff:
        return "no outcome changed"
    lines = [f"{len(diff)} outcome(s) changed:", f"  {'episode':<16}{'planner':<14}{'field':<15}{'golden':>20}  now"]
    lines += [f"  {e:<16}{p:<14}{f:<15}{str(g):>20}  {n}" for e, p, f, g, n in diff]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="python -m langrrt.evaluation.regress", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bless", action="store_true", help="rewrite the goldens with this run's outcomes")
    ap.add_argument("--select", action="store_true", help="rewrite the episode files from SELECTION")
    ap.add_argument("--golden", default=str(SUITE / "golden.json"), help="the goldens' file")
    ap.add_argument("--only", help="episodes to run, separated by commas (default: all)")
    ap.add_argument("--planners", default=",".join(PLANNERS), help="planners to run (default: all)")
    args = ap.parse_args(argv)
    if any(os.environ.get(k) != v for k, v in PINNED_ENV.items()):  # before torch loads: its kernels are chosen once
        os.execve(sys.executable, [sys.executable, "-m", "langrrt.evaluation.regress", *argv], {**os.environ, **PINNED_ENV})
    if args.select:
        for p in select_episodes():
            print(f"wrote {p.relative_to(ROOT)}")
        return 0
    planners = tuple(p for p in args.planners.split(",") if p)
    bad = set(planners) - set(PLANNERS)
    if bad:
        print(f"error: --planners: unknown {', '.join(sorted(bad))} (expected {', '.join(PLANNERS)})", file=sys.stderr)
        return 2
    now = run_suite(args.only.split(",") if args.only else None, planners)
    golden_path = Path(args.golden)
    golden = json.loads(golden_path.read_text()) if golden_path.exists() else {}
    print(format_table(now))
    if args.bless:
        merged = {**golden, **{ep: {**golden.get(ep, {}), **row} for ep, row in now.items()}}
        diff = changes(golden, merged)
        with tempfile.NamedTemporaryFile("w", dir=golden_path.parent, delete=False, suffix=".tmp") as tmp:
            tmp.write(json.dumps(merged, indent=1, sort_keys=True) + "\n")
        os.replace(tmp.name, golden_path)
        print(format_changes(diff))
        print(f"wrote {golden_path}")
        return 0
    if args.only or planners != PLANNERS:
        golden = {ep: {p: o for p, o in row.items() if p in planners} for ep, row in golden.items() if ep in now}
    diff = changes(golden, now)
    print(format_changes(diff))
    for e, p, f, g, n in diff:
        print(f"regression: {e} {p}: {f} is {n}, golden {g}", file=sys.stderr)
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
