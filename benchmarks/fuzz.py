"""A fuzz campaign over every entry point (issue: reliability).

    python benchmarks/fuzz.py --count 100000 --seed 0 [--workers 2] [--json]

Random and mutated inputs — taken from real files, then fields deleted, retyped, made non-finite
or huge, objects overlapped or pushed out of bounds, tokens dropped, swapped or replaced — at:
map JSON (World), state JSON (World.state_from_json), command trees (check_tree, Oracle), command
text (parse), plans of mutated episodes, export folders (a mutated manifest.json, TorchScript
loaded through langrrt._torch), and `langrrt` command lines (in-process, with --out files).

It counts, and all must be 0: crashes (a worker process killed by a signal; the input that did it
is reported), hangs (an input over its CPU-time limit, or ten times that in wall time), exceptions other than the project's input
errors (InputError, ParseError, TreeSyntaxError, EpisodeError; a usage error's exit status 2 on
the command line), and outputs written despite an error (an --out file after a failed command).
Inputs are drawn from one seeded generator per input (seed, index), so any finding replays alone:
`--only INDEX`.
"""

from __future__ import annotations

import argparse
import copy
import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np

KINDS = [("map", 30), ("state", 20), ("tree", 15), ("text", 12), ("plan", 5), ("cli", 17.8), ("export", 0.2)]
#: Per-input limits in CPU seconds of the worker (user + system, all its threads): a loaded machine
#: stretches wall time, not CPU time, so only a real hang (or a runaway loop) reaches them. The
#: slowest honest inputs take about a tenth of these (a text with an unknown word, ~1 s; a plan, ~2 s).
LIMIT_S = {"map": 10, "state": 10, "tree": 10, "text": 30, "plan": 60, "cli": 90, "export": 90}
#: A hang that sleeps (blocked on a lock or a pipe) spends no CPU: wall time this many times the
#: CPU limit also counts as a hang.
WALL_FACTOR = 10
ROOT = Path(__file__).resolve().parents[1]


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


# ---------------------------------------------------------------------------------------------
# Mutations

_ODD = [None, True, False, 0, -1, 1e308, -1e308, float("nan"), float("inf"), float("-inf"), 2**63, -2**70, "", "x",
        "red", [], {}, [1, 2], {"a": 1}, "\u0000", "é" * 50, 0.5, 1e-320]


def _odd(rng):
    return copy.deepcopy(_ODD[int(rng.integers(len(_ODD)))])


def mutate(value, rng, depth=0):
    """A copy of a JSON-like value with a few random edits somewhere inside."""
    value = copy.deepcopy(value)
    for _ in range(int(rng.integers(1, 4))):
        value = _mutate_once(value, rng, depth)
    return value


def _mutate_once(v, rng, depth):
    r = rng.random()
    if isinstance(v, dict) and v and r < 0.85:
        key = list(v)[int(rng.integers(len(v)))]
        op = rng.random()
        if op < 0.2:
            del v[key]
        elif op < 0.3:
            v[key + "_x" if isinstance(key, str) else key] = _odd(rng)
        else:
            v[key] = _mutate_once(v[key], rng, depth + 1)
        return v
    if isinstance(v, list) and v and r < 0.85:
        i = int(rng.integers(len(v)))
        op = rng.random()
        if op < 0.15:
            v.pop(i)
        elif op < 0.3:
            v.insert(i, copy.deepcopy(v[int(rng.integers(len(v)))]))  # a duplicate: objects overlapped
        elif op < 0.35:
            v.extend(copy.deepcopy(v) * int(rng.integers(1, 4)))
        else:
            v[i] = _mutate_once(v[i], rng, depth + 1)
        return v
    if isinstance(v, (int, float)) and not isinstance(v, bool) and r < 0.7:
        choices = [v * 1000, -v, v + rng.normal() * 5, v + 1e-9, 0, float("nan"), float("inf"), 1e300,
                   int(v) if math.isfinite(v) else 0]
        return choices[int(rng.integers(len(choices)))]
    return _odd(rng)


def _mutate_text(text: str, rng, words) -> str:
    toks = text.split()
    for _ in range(int(rng.integers(1, 4))):
        op = rng.random()
        if op < 0.25 and toks:
            toks.pop(int(rng.integers(len(toks))))
        elif op < 0.5:
            toks.insert(int(rng.integers(len(toks) + 1)), words[int(rng.integers(len(words)))])
        elif op < 0.7 and len(toks) > 1:
            i, j = rng.integers(len(toks), size=2)
            toks[i], toks[j] = toks[j], toks[i]
        elif op < 0.85 and toks:
            t = toks[int(rng.integers(len(toks)))]
            k = int(rng.integers(len(t) + 1))
            toks[int(rng.integers(len(toks)))] = t[:k] + chr(int(rng.integers(32, 0x2FF))) + t[k:]
        else:
            toks.append("(" * int(rng.integers(0, 3)) + ")" * int(rng.integers(0, 3)))
    return " ".join(toks)


# ---------------------------------------------------------------------------------------------
# The campaign


class Campaign:
    def __init__(self, seed: int, tmp: Path):
        import langrrt
        from langrrt import _core
        from langrrt.episodes.scenario import generate_episode
        from langrrt.language.lexicon import LEXICON

        self.langrrt, self.core, self.seed, self.tmp = langrrt, _core, seed, tmp
        self.episodes = [generate_episode(split, 5, i) for split in ("test", "obstacles", "cuplid", "door", "seq-2")
                         for i in range(4)]
        self.worlds = [_core.World(e["map"]) for e in self.episodes]
        self.states = []
        for w in self.worlds:
            s = w.initial_state()
            self.states.append(w.state_to_json(w.extend(s, (0.1, 0.0, 0.2)) or s))
        self.words = sorted(LEXICON) + ["seq", "(", ")", "the", "pick", "up", "dog", "and", "then", "please", "0", ""]
        self.export = None
        try:
            from langrrt.models.export import fresh_export
            from langrrt.planning.plan import default_model

            self.export = fresh_export(default_model("ours"))
        except Exception:  # noqa: BLE001 (no export here: that part of the campaign is skipped)
            self.export = None
        from langrrt.io import EpisodeError
        from langrrt.language.parser import ParseError
        from langrrt.language.tree import TreeSyntaxError

        self.expected = (_core.InputError, ParseError, TreeSyntaxError, EpisodeError)

    def case(self, index: int):
        rng = np.random.default_rng([self.seed, index])
        kinds, weights = zip(*KINDS)
        kind = kinds[int(rng.choice(len(kinds), p=np.array(weights) / sum(weights)))]
        if kind == "export" and self.export is None:
            kind = "map"
        return kind, rng

    def run(self, index: int) -> str | None:
        """None if the input was handled (accepted or refused with an input error), else what went wrong."""
        kind, rng = self.case(index)
        k = int(rng.integers(len(self.episodes)))
        ep, world = self.episodes[k], self.worlds[k]
        if kind == "map":
            m = mutate(ep["map"], rng)
            self.core.World(m)
        elif kind == "state":
            world.state_from_json(mutate(self.states[k], rng))
        elif kind == "tree":
            t = _mutate_text(ep["tree"].replace("(", "( ").replace(")", " )"), rng, self.words)
            if rng.random() < 0.5:
                self.core.check_tree(t)
            else:
                self.core.Oracle(world, t)
        elif kind == "text":
            from langrrt.language import parse

            parse(_mutate_text(ep.get("command") or "grab the ball", rng, self.words))
        elif kind == "plan":
            bad = mutate(ep, rng) if rng.random() < 0.7 else dict(ep, command=None, tree=_mutate_text(ep["tree"], rng, self.words))
            if not isinstance(bad, dict):
                bad = {"map": bad}
            self.langrrt.plan(bad, "oracle" if bad.get("tree") else "rrt", nodes=int(rng.integers(1, 60)),
                              seed=int(rng.integers(1000)))
        elif kind == "cli":
            return self._cli(rng, k)
        elif kind == "export":
            return self._export(rng)
        return None

    def _cli(self, rng, k) -> str | None:
        from langrrt.cli import main

        folder = self.tmp / f"cli{os.getpid()}"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        ep_path = folder / "ep.json"
        ep = self.episodes[k]
        ep_path.write_text(json.dumps(mutate(ep, rng) if rng.random() < 0.6 else ep, allow_nan=True))
        out = folder / "out.json"
        sub = ["plan", "judge", "render", "parse", "maps", "eval", "export", "diagnose", "explain", "nosuch"]
        cmd = sub[int(rng.integers(len(sub)))]
        flags = {
            "plan": ["--episode", str(ep_path), "--planner", str(rng.choice(["rrt", "oracle", "ours", "bad"])),
                     "--nodes", str(rng.choice(["20", "0", "-3", "x", "1e9"])), "--out", str(out)],
            "judge": ["--episode", str(ep_path), "--states", str(ep_path)],
            "render": ["--episode", str(ep_path), "--out", str(folder / "out.png"),
                       "--px-per-m", str(rng.choice(["40", "0", "-1", "nan", "1e6"]))],
            "parse": [_mutate_text(ep.get("command") or "grab ball", rng, self.words)],
            "maps": ["--split", str(rng.choice(["test", "nosuch", ""])), "--count", str(rng.choice(["0", "-1", "x"])),
                     "--seed", "1", "--out", str(folder / "maps")],
            "eval": ["--experiment", str(rng.choice(["concepts", "nosuch"])), "--count", str(rng.choice(["0", "x", "-2"])),
                     "--planners", str(rng.choice(["oracle", "nosuch", ""]))],
            "export": ["--model", str(folder), "--out", str(folder / "exp")],
            "diagnose": ["--model", str(folder), "--data", str(folder)],
            "explain": ["--episode", str(ep_path), "--out", str(folder / "x.png"), "--model", str(folder)],
            "nosuch": [],
        }[cmd]
        if rng.random() < 0.3 and flags:
            flags.pop(int(rng.integers(len(flags))))
        if rng.random() < 0.2:
            flags.append(str(rng.choice(["--json", "--bogus", "--seed", "--seed=-5"])))
        argv = [cmd, *flags]
        code = 0
        buf = io.StringIO()
        try:
            with redirect_stdout(buf), redirect_stderr(buf):
                code = main(argv)
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 2
        if code not in (0, 2):
            return f"cli exit status {code}: {argv}"
        if code != 0:
            written = [p.name for p in (out, folder / "out.png", folder / "x.png") if p.exists()]
            if written or (folder / "exp").exists():
                return f"cli wrote {written or ['exp']} despite an error: {argv}"
        return None

    def _export(self, rng) -> str | None:
        from langrrt import _torch

        folder = self.tmp / f"exp{os.getpid()}"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(self.export, folder)
        m = json.loads((folder / "manifest.json").read_text())
        op = rng.random()
        if op < 0.6:
            (folder / "manifest.json").write_text(json.dumps(mutate(m, rng), allow_nan=True))
        elif op < 0.8:
            files = sorted(p for p in folder.rglob("*.pt"))
            victim = files[int(rng.integers(len(files)))]
            data = bytearray(victim.read_bytes())
            if rng.random() < 0.5:
                victim.write_bytes(bytes(data[: int(rng.integers(len(data)))]))
            else:
                for _ in range(8):
                    data[int(rng.integers(len(data)))] = int(rng.integers(256))
                victim.write_bytes(bytes(data))
        else:
            (folder / "manifest.json").write_text(json.dumps(m)[: int(rng.integers(1, 400))])
        try:
            _torch.Lexicon(str(folder))
        except RuntimeError as e:  # libtorch's own errors while reading a corrupted archive
            if not str(e).startswith("libtorch:"):
                raise
        return None

    def guarded(self, index: int) -> tuple[str, str] | None:
        kind, _ = self.case(index)
        signal.signal(signal.SIGPROF, _alarm)
        signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_PROF, LIMIT_S[kind])
        signal.setitimer(signal.ITIMER_REAL, LIMIT_S[kind] * WALL_FACTOR)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        try:
            problem = self.run(index)
        except _Hang:
            return "hang", (f"{kind} #{index}: over {LIMIT_S[kind]} s of CPU or {LIMIT_S[kind] * WALL_FACTOR} s of wall time "
                            f"({time.process_time() - cpu0:.1f} s CPU, {time.perf_counter() - wall0:.1f} s wall)")
        except self.expected:
            problem = None
        except Exception as e:  # noqa: BLE001 (counting them is the point)
            return "exception", f"{kind} #{index}: {type(e).__name__}: {str(e)[:160]}"
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.setitimer(signal.ITIMER_REAL, 0)
        return ("stray", problem) if problem and "despite" in problem else (("exception", problem) if problem else None)


def _worker(seed: int, start: int, stop: int, progress: Path, tmp: Path) -> int:
    """Runs inputs start..stop-1, writing each index to `progress` before it runs and each finding after."""
    camp = Campaign(seed, tmp)
    with open(progress, "a", buffering=1) as log:
        for i in range(start, stop):
            log.write(f"start {i}\n")
            found = camp.guarded(i)
            if found:
                log.write(json.dumps({"index": i, "kind": found[0], "what": found[1]}) + "\n")
    return 0


def campaign(count: int, seed: int, workers: int, only: int | None = None) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="langrrt-fuzz."))
    t0 = time.perf_counter()
    findings: list[dict] = []
    crashes = 0
    try:
        if only is not None:
            camp = Campaign(seed, tmp)
            found = camp.guarded(only)
            findings = [] if not found else [{"index": only, "kind": found[0], "what": found[1]}]
            counts = {k: sum(f["kind"] == k for f in findings) for k in ("crash", "hang", "exception", "stray")}
            return {"count": 1, "seed": seed, "crashes": 0, "hangs": counts["hang"], "exceptions": counts["exception"],
                    "strays": counts["stray"], "findings": findings}
        chunks = np.array_split(np.arange(count), max(1, workers))
        todo = [(int(c[0]), int(c[-1]) + 1) for c in chunks if len(c)]
        while todo:
            procs = []
            for start, stop in todo:
                log = tmp / f"progress-{start}.log"
                p = subprocess.Popen([sys.executable, __file__, "--worker", str(seed), str(start), str(stop), str(log),
                                      str(tmp)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     env={**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"})
                procs.append((p, start, stop, log))
            todo = []
            for p, start, stop, log in procs:
                _, err = p.communicate()
                lines = log.read_text().splitlines() if log.exists() else []
                last = start
                for line in lines:
                    if line.startswith("start "):
                        last = int(line.split()[1])
                    elif line.startswith("{"):
                        findings.append(json.loads(line))
                log.unlink(missing_ok=True)
                if p.returncode != 0:  # a crash: the input it was on; go on after it
                    crashes += 1
                    findings.append({"index": last, "kind": "crash",
                                     "what": f"worker exit {p.returncode}: {err.decode()[-300:]}"})
                    if last + 1 < stop:
                        todo.append((last + 1, stop))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    counts = {k: sum(f["kind"] == k for f in findings) for k in ("crash", "hang", "exception", "stray")}
    return {"count": count, "seed": seed, "workers": workers, "seconds": round(time.perf_counter() - t0, 1),
            "kinds": dict(KINDS), **{f"{k}es" if k == "crash" else f"{k}s": v for k, v in counts.items()},
            "findings": findings[:50]}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--worker":
        seed, start, stop, log, tmp = argv[1:]
        return _worker(int(seed), int(start), int(stop), Path(log), Path(tmp))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", type=int, help="replay one input by its index")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = campaign(args.count, args.seed, args.workers, args.only)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"{res['count']} inputs, seed {res['seed']}: crashes {res.get('crashes', 0)}, hangs {res.get('hangs', 0)}, "
              f"other exceptions {res.get('exceptions', 0)}, stray outputs {res.get('strays', 0)}"
              + (f" ({res['seconds']} s)" if "seconds" in res else ""))
        for f in res["findings"][:20]:
            print(f"  #{f['index']} {f['kind']}: {f['what']}")
    bad = any(res.get(k) for k in ("crashes", "hangs", "exceptions", "strays")) or (args.only is not None and res["findings"])
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
