"""The scripted regression suite (`make regress`, `make regress-bless`; `make test` runs it).

A fixed set of episodes under tests/regression/episodes (every verb, seq, each generalisation
split; each file the whole episode with the nodes and seed it is planned with), planned by plain
RRT, RRT+Oracle, the Python guide with the default model and `langrrt-plan` with its export. What
is promised, and how it is checked (tests/regression/golden.json and network.json):

- **Exact, on every x86-64 machine**: the plans of plain RRT and RRT+Oracle (the oracle's verdict
  and its reason, which prints the thresholds; nodes; the path's moves and length; hashes of the
  path and of the whole tree rounded to 1e-6 m, so a changed contact anywhere shows). The world (Box2D, FCL,
  the renderer), the oracle, the parser and OMPL are compiled without fast-math or FMA contraction
  and use no vendor kernels, so their arithmetic is the same on every CPU: these held bit for bit on
  AMD EPYC and on the Intel machine that wrote the goldens.
- **The two learned guides, each against its own golden**: the Python guide (PyTorch) and
  `langrrt-plan` (its own per-node loops, cpp/torchscript/node_kernels.h) answer alike to float
  rounding (tests/python/test_torchscript.py compares them on every node of a tree), and their
  trees part where a rounding tips a choice, as two CPUs' do (measured on this suite: 3 of 24
  episodes with another verdict or stop probability). So each has a golden of its own.
- **The weights**: a digest of each module's parameters in model.pt (exact): any changed weight,
  even one whose effect is below the CPU's rounding, fails the suite and names the module.
- **The network, at a tolerance**: every exported module's outputs and the Python guide's numbers
  on fixed inputs (network_golden.py), within network_golden.TOLERANCE of their scale.
- **The learned plans, at a tolerance**: the verdict and the chosen node's stop probability of
  each learned guide on each episode; at most LEARNED_FLIPS episodes of a guide may differ from its
  golden (in verdict, or in stop probability by more than STOP_TOLERANCE).

Why the learned trees are not pinned bit for bit: the network's last bits differ between CPUs, and
a search tree turns a 1e-7 difference into another tree whenever a node's weighted selection or a
contact lands on the other side of a boundary. The suite pins the kernels for its own runs
(PINNED_ENV: ATen's AVX2 code, oneDNN limited to AVX2, MKL's COMPATIBLE branch, one thread), which
makes runs repeatable on one machine, but it cannot make two CPUs agree. Measured (2026-12, AMD
EPYC, AVX2, no AVX-512, against goldens from an Intel machine): all 40 RRT and RRT+Oracle outcomes
held; 26 of 26 learned-guide paths changed, most by 1e-9 m (path hashes only), three by whole moves
(seq-2 43 -> 41 moves). Each of the three kernel families changes the trees on its own when switched
on one machine (ATen default vs AVX2, oneDNN SSE4.1 vs AVX2, MKL COMPATIBLE vs AUTO); and on the
AMD machine MKL_CBWR=AVX2 gives bit for bit the results of MKL_CBWR=AUTO, as Intel documents for
non-Intel CPUs ("the AUTO branch is used instead"): the AVX2 pin the goldens relied on did not pin
MKL there. oneDNN's JIT kernels also pick their blocking from the caches they detect, which differ
between CPUs. Across those kernel paths the network's outputs moved by at most 1.7e-5 of their
scale, and each tree stayed within 1e-5 m of its twin for its first 15-300 nodes.

    python -m langrrt.evaluation.regress            # compare; a table of what changed; exit 1 on any change
    python -m langrrt.evaluation.regress --bless    # rewrite the goldens; the same table shows what moved
    python -m langrrt.evaluation.regress --select   # (re)write the episode files (seeds below)

The kernels of PINNED_ENV are set only where the environment does not set them already, so the
suite can be run on another kernel path (the tests do, as a stand-in for another CPU).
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
#: The suite's runs: two planners (rrt, oracle) and the two paths of the learned guide (the Python
#: guide, langrrt-plan's TorchScript one); not planning.defaults.PLANNERS, the planners by name.
RUNS = ("rrt", "oracle", "python", "langrrt-plan")
EXACT = ("rrt", "oracle")  #: planners whose outcomes are golden bit for bit on every machine
LEARNED = ("python", "langrrt-plan")  #: the learned guides: each near its own golden
FIELDS = ("success", "nodes", "path_moves", "path_length_m", "path_sha", "stop_prob", "reason")
TREE_FIELD = "tree_sha"  #: the exact planners' whole tree, hashed: a changed contact anywhere in it shows
LEARNED_FIELDS = ("success", "stop_prob")  #: what a learned guide's golden keeps
LEARNED_FLIPS = 2  #: learned episodes that may differ from their golden (a CPU's rounding can flip a tree)
STOP_TOLERANCE = 0.05  #: |stop probability - golden| beyond which a learned episode counts as differing
FORMAT = 3  #: golden.json's layout (3: a learned golden per guide)
#: Numerics pinned for the suite's own runs where the environment does not say otherwise (see above).
PINNED_ENV = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2", "MKL_CBWR": "COMPATIBLE",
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


def _digest(rows) -> str:
    return hashlib.sha256(json.dumps([[round(v, 6) for v in r] for r in rows]).encode()).hexdigest()[:16]


def outcome(result: dict) -> dict:
    """The golden fields of a `langrrt plan --json`-shaped result (and TREE_FIELD where it carries
    the search tree's edges as "search_tree": the JSON's "tree" is the command's)."""
    from ..planning.plan import path_length

    out = {"success": result["success"], "nodes": result["nodes"], "path_moves": len(result["moves"]),
           "path_length_m": round(path_length(result["path"]), 6), "path_sha": _digest(result["path"]),
           "stop_prob": round(float(result["stop_prob"]), 6), "reason": result.get("reason", "")}
    if result.get("search_tree"):
        out[TREE_FIELD] = _digest(result["search_tree"])
    return out


def _plan_exe() -> str:
    exe = Path(sys.executable).with_name("langrrt-plan")
    if not exe.exists():
        raise SystemExit("error: langrrt-plan is not built (make setup)")
    return str(exe)


def _episode_files(names: list[str] | None) -> list[Path]:
    files = sorted((SUITE / "episodes").glob("*.json"))
    if names:
        files = [f for f in files if f.stem in names]
        if not files:
            raise SystemExit(f"error: no regression episode named {', '.join(names)}")
    return files


def _default_export():
    from ..models.export import export_dir, fresh_export
    from ..planning.plan import default_model

    model = default_model("ours")
    export = fresh_export(model)
    if export is None:
        raise SystemExit(f"error: no export of the default model at {export_dir(model)} (make setup writes it)")
    return model, export


def run_suite(names: list[str] | None = None, planners: tuple = RUNS, params: dict | None = None) -> dict:
    """{episode: {planner: outcome}} for the suite's episodes (or those `names`); `params` set
    planner tunables (as `plan(**params)`; the sensitivity tests change one)."""
    import torch

    from .. import _core
    from ..planning.plan import plan

    torch.set_num_threads(1)
    params = params or {}
    export = _default_export()[1] if "langrrt-plan" in planners else None
    out = {}
    for f in _episode_files(names):
        ep = json.loads(f.read_text())
        nodes, seed = ep["regress"]["nodes"], ep["regress"]["plan_seed"]
        world = _core.World(ep["map"])
        row = {}
        for p in planners:
            if p == "langrrt-plan":
                if params:
                    raise SystemExit("error: --param: langrrt-plan is run with the planner's defaults only")
                r = subprocess.run([_plan_exe(), "--episode", str(f), "--model", str(export), "--nodes", str(nodes),
                                    "--seed", str(seed), "--json"], capture_output=True, text=True, env=os.environ)
                if r.returncode != 0:
                    raise SystemExit(f"error: langrrt-plan on {f.name}: {r.stderr.strip()}")
                row[p] = outcome(json.loads(r.stdout))
            else:
                name, kw = ("ours", {"guide_path": "python"}) if p == "python" else (p, {})
                res = plan(ep, name, nodes=nodes, seed=seed, world=world, **kw, **params)
                row[p] = outcome({"success": res.success, "nodes": res.nodes, "path": res.path, "moves": res.moves,
                                  "stop_prob": res.stop_prob, "reason": res.reason,
                                  "search_tree": res.tree if p in EXACT else None})
        out[f.stem] = row
    return out


def weight_digests(model: str | os.PathLike) -> dict:
    """{module: sha256 of its parameters (names, shapes and bytes)} of a model folder's model.pt:
    "cnn", "fovea", "head", "words.<word>_<arity>"."""
    import torch

    state = torch.load(Path(model) / "model.pt", map_location="cpu", weights_only=True)["model"]
    digests: dict = {}
    for name in sorted(state):
        parts = name.split(".")
        module = ".".join(parts[:2]) if parts[0] in ("words", "heads") else parts[0]
        t = state[name].contiguous()
        h = digests.setdefault(module, hashlib.sha256())
        h.update(f"{name}:{t.dtype}:{tuple(t.shape)}:".encode())
        h.update(t.numpy().tobytes())
    return {m: h.hexdigest()[:16] for m, h in digests.items()}


def network_outputs(names: list[str] | None = None, model=None, export=None) -> dict:
    """{episode: {"modules": ..., "guide": ...}} and {"lexicon": {"modules": ...}}: network_golden's
    outputs on the suite's fixed inputs, for the default model (or `model` with its `export`)."""
    from .. import _core
    from ..models.loading import load_model
    from ..planning.plan import plan
    from . import network_golden as ng

    if model is None:
        model, export = _default_export()
    modules = ng.ExportedModules(Path(export))
    net = load_model(model)
    files = _episode_files(names)
    out = {}
    for f in files:
        ep = json.loads(f.read_text())
        path = plan(ep, "oracle", nodes=ep["regress"]["nodes"], seed=ep["regress"]["plan_seed"],
                    world=_core.World(ep["map"]))
        out[f.stem] = {"modules": ng.module_outputs(modules, ep, seed=0),
                       "guide": ng.guide_chain(net, ep, path.states, path.moves)}
    if not names:
        first = json.loads(_episode_files(None)[0].read_text())
        out["lexicon"] = {"modules": ng.lexicon_outputs(modules, first, seed=1), "guide": {}}
    return out


# ---------------------------------------------------------------------------------------------
# Comparisons: each returns (episode, what, field, golden, now) for everything that moved.

def exact_changes(golden: dict, now: dict) -> list[tuple]:
    diff = []
    for ep in sorted(set(golden) | set(now)):
        g, n = golden.get(ep, {}), now.get(ep, {})
        for p in sorted(set(g) | set(n)):
            if p not in n and ep in now:
                continue  # not run this time (--planners)
            gf, nf = g.get(p, {}), n.get(p, {})
            for field in FIELDS + (TREE_FIELD,):
                if gf.get(field) != nf.get(field):
                    diff.append((ep, p, field, gf.get(field, "(none)"), nf.get(field, "(none)")))
    return diff


def _moved(a: dict, b: dict) -> tuple | None:
    """(field, a's, b's) where learned outcome b differs from a: the verdict, or the stop probability
    by more than STOP_TOLERANCE."""
    if a["success"] != b["success"]:
        return "success", a["success"], b["success"]
    if abs(a["stop_prob"] - b["stop_prob"]) > STOP_TOLERANCE:
        return "stop_prob", a["stop_prob"], b["stop_prob"]
    return None


def learned_changes(golden: dict, now: dict) -> list[tuple]:
    """Episodes whose learned verdict flipped or whose stop probability moved past STOP_TOLERANCE,
    for either learned guide, if there are more than LEARNED_FLIPS of them for it (else none: a
    CPU's rounding may do that much)."""
    out = []
    for p in LEARNED:
        moved = []
        for ep in sorted(set(golden) | set(now)):
            g, n = golden.get(ep, {}).get(p), now.get(ep, {}).get(p)
            if n is None and ep in now:
                continue
            if g is None or n is None:
                moved.append((ep, p, "episode", "(none)" if g is None else "present", "(none)" if n is None else "present"))
            elif (m := _moved(g, n)) is not None:
                moved.append((ep, p) + m)
        out += moved if len(moved) > LEARNED_FLIPS else []
    return out


def weight_changes(golden: dict, now: dict) -> list[tuple]:
    return [("model.pt", "weights", m, golden.get(m, "(none)"), now.get(m, "(none)"))
            for m in sorted(set(golden) | set(now)) if golden.get(m) != now.get(m)]


def network_changes(golden: dict, now: dict) -> list[tuple]:
    from . import network_golden as ng

    diff = []
    for ep in sorted(now):
        for kind in ("modules", "guide"):
            diff += [(e, f"network/{kind}", name, g, n)
                     for e, name, g, n in ng.compare(golden.get(ep, {}).get(kind, {}), now[ep][kind], ep, kind)]
    return diff


def learned_golden(now: dict) -> dict:
    return {ep: {p: {f: row[p][f] for f in LEARNED_FIELDS} for p in LEARNED if p in row}
            for ep, row in now.items() if any(p in row for p in LEARNED)}


# ---------------------------------------------------------------------------------------------
# Reports and the command line

def format_table(now: dict) -> str:
    lines = [f"{'episode':<16}" + "".join(f"{p:>22}" for p in RUNS)]
    for ep, row in sorted(now.items()):
        cells = []
        for p in RUNS:
            o = row.get(p)
            cells.append(f"{'-':>22}" if o is None else f"{('ok' if o['success'] else 'fail'):>6} {o['nodes']:>4} n {o['path_moves']:>3} mv {o['stop_prob']:.2f}")
        lines.append(f"{ep:<16}" + "".join(f"{c:>22}" for c in cells))
    return "\n".join(lines)


def format_changes(diff) -> str:
    if not diff:
        return "no outcome changed"
    lines = [f"{len(diff)} outcome(s) changed:", f"  {'episode':<16}{'planner':<16}{'field':<36}{'golden':>22}  now"]
    lines += [f"  {e:<16}{p:<16}{f:<36}{str(g):>22}  {n}" for e, p, f, g, n in diff[:200]]
    if len(diff) > 200:
        lines.append(f"  ... and {len(diff) - 200} more")
    return "\n".join(lines)


def _write(path: Path, text: str) -> None:
    with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as tmp:
        tmp.write(text)
    os.chmod(tmp.name, 0o644)
    os.replace(tmp.name, path)


def _pairs(items: list[str] | None, flag: str) -> dict:
    """{NAME: number} from NAME=NUMBER arguments; a malformed one exits naming it."""
    out = {}
    for item in items or []:
        name, _, value = item.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            raise SystemExit(f"error: {flag} {item!r}: expected NAME=NUMBER") from None
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="python -m langrrt.evaluation.regress", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bless", action="store_true", help="rewrite the goldens with this run's outcomes")
    ap.add_argument("--select", action="store_true", help="rewrite the episode files from SELECTION")
    ap.add_argument("--golden", default=str(SUITE / "golden.json"), help="the goldens' file")
    ap.add_argument("--network-golden", default=str(SUITE / "network.json"), help="the network goldens' file")
    ap.add_argument("--only", help="episodes to run, separated by commas (default: all)")
    ap.add_argument("--planners", default=",".join(RUNS), help="planners to run (default: all)")
    ap.add_argument("--no-network", action="store_true", help="skip the network's goldens")
    ap.add_argument("--model", help="check this model folder's network (with its export) instead of the default")
    ap.add_argument("--param", action="append", metavar="NAME=VALUE", help="set a planner tunable (sensitivity tests)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="set a world constant or oracle threshold for this run (sensitivity tests)")
    args = ap.parse_args(argv)
    missing = {k: v for k, v in PINNED_ENV.items() if k not in os.environ}
    if missing:  # before torch loads: its kernels are chosen once
        os.execve(sys.executable, [sys.executable, "-m", "langrrt.evaluation.regress", *argv], {**os.environ, **missing})
    if args.select:
        for p in select_episodes():
            print(f"wrote {p.relative_to(ROOT)}")
        return 0
    planners = tuple(p for p in args.planners.split(",") if p)
    bad = set(planners) - set(RUNS)
    if bad:
        print(f"error: --planners: unknown {', '.join(sorted(bad))} (expected {', '.join(RUNS)})", file=sys.stderr)
        return 2
    from .. import _core

    for name, value in _pairs(args.set, "--set").items():
        try:
            _core._set_constant(name, value)
        except _core.InputError as e:
            print(f"error: --set: {e}", file=sys.stderr)
            return 2
    names = args.only.split(",") if args.only else None
    golden_path, network_path = Path(args.golden), Path(args.network_golden)
    golden = json.loads(golden_path.read_text()) if golden_path.exists() else {}
    if golden and golden.get("format") != FORMAT:
        if not args.bless:
            print(f"error: {golden_path}: format {golden.get('format')!r}, expected {FORMAT} (make regress-bless)",
                  file=sys.stderr)
            return 2
        # format 1 held every planner's exact outcome per episode, format 2 one learned golden (the
        # Python guide's): keep the exact planners' to compare
        exact = golden.get("exact", {}) if golden.get("format") == 2 else golden
        golden = {"exact": {ep: {p: o for p, o in row.items() if p in EXACT} for ep, row in exact.items()}}
    params = _pairs(args.param, "--param")
    now = run_suite(names, planners, params)
    network_golden = json.loads(network_path.read_text()) if network_path.exists() and not args.no_network else {}
    check_network = not args.no_network
    model, export = (args.model, Path(args.model) / "torchscript") if args.model else _default_export()
    net_now = network_outputs(names, model, export) if check_network else {}
    weights_now = weight_digests(model) if check_network else {}
    print(format_table(now))
    exact_now = {ep: {p: o for p, o in row.items() if p in EXACT} for ep, row in now.items()}
    exact_golden = golden.get("exact", {})
    if names or set(planners) != set(RUNS):
        exact_golden = {ep: {p: o for p, o in row.items() if p in planners} for ep, row in exact_golden.items() if ep in now}
    learned_g = {ep: o for ep, o in golden.get("learned", {}).items() if ep in now} if names else golden.get("learned", {})
    diff = exact_changes(exact_golden, exact_now)
    if any(p in planners for p in LEARNED):
        diff += learned_changes(learned_g, now)
    if check_network:
        diff += weight_changes(golden.get("weights", {}), weights_now) + network_changes(network_golden, net_now)
    if args.bless:
        from . import network_golden as ng

        merged = {"format": FORMAT,
                  "exact": {**golden.get("exact", {}),
                            **{ep: {**golden.get("exact", {}).get(ep, {}), **row} for ep, row in exact_now.items()}},
                  "learned": {**golden.get("learned", {}),
                              **{ep: {**golden.get("learned", {}).get(ep, {}), **row} for ep, row in learned_golden(now).items()}},
                  "weights": weights_now if check_network else golden.get("weights", {})}
        _write(golden_path, json.dumps(merged, indent=1, sort_keys=True) + "\n")
        if check_network:
            _write(network_path, ng.dumps({**network_golden, **net_now}))
        print(format_changes(diff))
        print(f"wrote {golden_path}" + (f" and {network_path}" if check_network else ""))
        return 0
    print(format_changes(diff))
    for e, p, f, g, n in diff[:50]:
        print(f"regression: {e} {p}: {f} is {n}, golden {g}", file=sys.stderr)
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
