"""Few-shot words (issue: learning, item 5): a noun held out of training, then learnt alone.

    python benchmarks/few_shot.py --word ball --data data/demos --val-data data/val \
        --base-minutes 60 --shots 10,30,100 --count 60 --seed 9700 --workers 2 --out out/few-shot

1. Two base models, compositional and BoW, trained with the shipped recipe on every demonstration
   whose command does not use the word (`langrrt train --exclude-word WORD`): OUT/base-compositional
   and OUT/base-bow (`--base-minutes` each, both at once on one thread each; resumed if cut off).
2. For each number of shots N: `langrrt train --new-word WORD --from BASE --limit N`, only the
   word's modules learning, on the first N demonstrations of `--data` that use it (OUT/ARCH-N).
3. Every model on the same test episodes whose command uses the word (verified episodes of test-2
   and test-56 at `--seed`, the first `--count` of each that use it), 500 nodes, planner seed 1:
   the word's object accuracy (its map's peak nearest an object of its shape, at the start state;
   chance beside it) and the planner's success; RRT+Oracle on the same episodes.

Every step is skipped when its output exists, so a rerun resumes. `--json-out` writes the table's
figures; the printed table is what the README carries.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from langrrt.models.recipe import SHIPPED_RECIPE, recipe_value

SPLITS = {"two": "test-2", "five_six": "test-56"}
ARCHS = {"compositional": "ours", "bow": "bow"}  # architecture -> the planner that uses it


def _langrrt(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "langrrt", *args])


def _wait(procs: list[subprocess.Popen]) -> None:
    codes = [p.wait() for p in procs]
    if any(codes):
        raise SystemExit(f"few_shot: a training failed (exit {codes})")


def train_bases(a, out: Path) -> dict:
    bases = {arch: out / f"base-{arch}" for arch in ARCHS}
    procs = []
    for arch, folder in bases.items():
        if (folder / "model.pt").exists():
            continue
        resume = ["--resume"] if (folder / "checkpoint.pt").exists() else []
        procs.append(_langrrt("train", "--data", a.data, "--arch", arch, "--out", str(folder), *SHIPPED_RECIPE,
                              "--exclude-word", a.word, "--minutes", str(a.base_minutes), *resume,
                              *(["--val-data", a.val_data] if a.val_data else [])))
    _wait(procs)
    return bases


def train_shots(a, out: Path, bases: dict) -> dict:
    models = {}
    for n in a.shots:
        procs = []
        for arch, base in bases.items():
            folder = models[(arch, n)] = out / f"{arch}-{n}"
            if not (folder / "model.pt").exists():
                frames, recurrent = a.shot_epochs
                procs.append(_langrrt("train", "--data", a.data, "--out", str(folder), "--new-word", a.word,
                                      "--from", str(base), "--limit", str(n), "--epochs-frames", str(frames),
                                      "--epochs-recurrent", str(recurrent), "--grip-weight", recipe_value("--grip-weight"),
                                      "--threads", "1", "--minutes", str(a.shot_minutes), "--quiet"))
        _wait(procs)  # the two architectures at once, one thread each
    return models


def _uses(job) -> bool:
    split, seed, index, word = job
    from langrrt.episodes.verify import verified_episode
    from langrrt.language.tree import parse_sexpr

    return word in parse_sexpr(verified_episode(split, seed, index)[0]["tree"]).words


def episodes_using(pool, word: str, split: str, seed: int, count: int, scan: int) -> list[int]:
    """Indices of the first `count` verified episodes of (split, seed) whose command uses `word`
    (a verified episode's command is known only once its check passed: a failed attempt redraws it)."""
    found: list[int] = []
    for start in range(0, scan, 100):
        jobs = [(split, seed, i, word) for i in range(start, min(start + 100, scan))]
        found += [i for (_, _, i, _), used in zip(jobs, pool.map(_uses, jobs)) if used]
        if len(found) >= count:
            break
    return found[:count]


def _job(job):
    split, seed, index, word, models, nodes = job
    import numpy as np
    import torch

    import langrrt
    from langrrt import _core
    from langrrt.episodes.verify import verified_episode
    from langrrt.language.tree import parse_sexpr
    from langrrt.models.basics import Plan, post_order
    from langrrt.models.cache import SceneCache
    from langrrt.models.objects import radii_of, score_map, visible
    from langrrt.models.view import GRID, SCENE_PPM, SCENE_SIZE, cell_world
    from langrrt.planning.plan import load_cached

    torch.set_num_threads(1)
    ep, _ = verified_episode(split, seed, index)
    world = _core.World(ep["map"])
    specs = ep["map"]["objects"]
    s0 = world.initial_state()
    cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
    shape = {i for i, o in enumerate(specs) if o["shape"] == word}
    out = {"verb": parse_sexpr(ep["tree"]).clauses[0].word,
           "oracle": bool(langrrt.plan(ep, "oracle", nodes=nodes, seed=1, world=world).success)}
    for name, (planner, folder) in models.items():
        net = load_cached(folder)
        scores = []
        cache = SceneCache(net, world)
        for clause in parse_sexpr(ep["tree"]).clauses:
            maps = cache.step([Plan.of(clause)], [s0], None)[0].attention
            for node, m in zip(post_order(clause), maps):
                if node.word == word:
                    s = score_map(m[0].numpy(), cells, np.asarray(s0.object_poses), radii_of(specs), visible(specs), shape)
                    if s is not None:
                        scores.append(s)
        r = langrrt.plan(ep, planner, nodes=nodes, seed=1, world=world, model=str(folder), guide_path="python")
        out[name] = {"success": bool(r.success), "accuracy": [float(s[0]) for s in scores],
                     "chance": [float(s[2]) for s in scores]}
    return out


def evaluate(a, models: dict) -> dict:
    results = {}
    for column, split in SPLITS.items():
        with ProcessPoolExecutor(max_workers=a.workers) as pool:
            indices = episodes_using(pool, a.word, split, a.seed, a.count, a.scan)
            runs = list(pool.map(_job, [(split, a.seed, i, a.word, models, a.nodes) for i in indices]))
        col = {"n": len(runs), "oracle": round(sum(r["oracle"] for r in runs) / max(len(runs), 1), 3)}
        for name in models:
            acc = [x for r in runs for x in r[name]["accuracy"]]
            chance = [x for r in runs for x in r[name]["chance"]]
            col[name] = {"success_rate": round(sum(r[name]["success"] for r in runs) / max(len(runs), 1), 3),
                         "object_accuracy": round(sum(acc) / len(acc), 3) if acc else None,
                         "object_chance": round(sum(chance) / len(chance), 3) if chance else None, "maps": len(acc)}
        results[column] = col
    return results


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--word", required=True, help="the noun held out")
    p.add_argument("--data", default="data/demos")
    p.add_argument("--val-data", default="")
    p.add_argument("--out", default="out/few-shot")
    p.add_argument("--base-minutes", type=float, default=60.0)
    p.add_argument("--shots", default="10,30,100")
    p.add_argument("--shot-minutes", type=float, default=10.0, help="budget of each few-shot training")
    p.add_argument("--shot-epochs", default=f"{recipe_value('--epochs-frames')},{recipe_value('--epochs-recurrent')}",
                   metavar="FRAMES,RECURRENT",
                   help="epochs of each few-shot training's frames and recurrent stages (default: the shipped recipe's)")
    p.add_argument("--full", action="append", default=[], metavar="ARCH=DIR",
                   help="a model trained on every demonstration, as a reference row (e.g. compositional=export/default)")
    p.add_argument("--count", type=int, default=60, help="test episodes per column that use the word")
    p.add_argument("--scan", type=int, default=2000, help="look at most this many episodes per column for them")
    p.add_argument("--seed", type=int, default=9700)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--nodes", type=int, default=500, help="planner budget")
    p.add_argument("--json-out")
    a = p.parse_args(argv)
    a.shots = [int(n) for n in a.shots.split(",")]
    try:
        a.shot_epochs = tuple(int(n) for n in a.shot_epochs.split(","))
        if len(a.shot_epochs) != 2 or min(a.shot_epochs) < 1:
            raise ValueError
    except ValueError:
        p.error(f"--shot-epochs: expected two positive numbers FRAMES,RECURRENT, got {a.shot_epochs!r}")
    out = Path(a.out)
    bases = train_bases(a, out)
    shots = train_shots(a, out, bases)
    models = {f"{arch} 0": (ARCHS[arch], bases[arch]) for arch in ARCHS}
    models |= {f"{arch} {n}": (ARCHS[arch], shots[(arch, n)]) for n in a.shots for arch in ARCHS}
    models |= {f"{arch} all": (ARCHS[arch], Path(d)) for arch, d in (f.split("=", 1) for f in a.full)}
    results = evaluate(a, models)
    print(f"few-shot '{a.word}': episode seed {a.seed}, {a.nodes} nodes, plan seed 1; "
          "success, and the word's object accuracy (chance) at the start")
    for column, col in results.items():
        print(f"{column} ({col['n']} episodes that use '{a.word}'): RRT+Oracle {col['oracle']:.3f}")
        for name in models:
            r = col[name]
            print(f"  {name:20s} success {r['success_rate']:.3f}  accuracy {r['object_accuracy']} ({r['object_chance']})")
    if a.json_out:
        Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json_out).write_text(json.dumps({"word": a.word, "seed": a.seed, "shots": a.shots,
                                                "models": {k: str(v[1]) for k, v in models.items()},
                                                "results": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
