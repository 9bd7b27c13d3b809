"""`langrrt eval`: the paper's experiments (DESIGN §7) on fresh, verified episodes, every planner
on the same episodes and planner seed, success judged by the oracle on the returned path."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

EXPERIMENTS = {
    "concepts": {"columns": {"two": "test-2", "five_six": "test-56"}, "nodes": 500},
    "generalisation": {"columns": {"obstacles": "obstacles", "cuplid": "cuplid", "door": "door"}, "nodes": 500},
    "sentences": {"columns": {"1": "seq-1", "2": "seq-2", "3": "seq-3"}, "nodes": 600},
}
PLANNERS = ("rnn", "bow", "ours", "oracle")
NAMES = {"rnn": "RNN-Only", "bow": "BoW", "ours": "Ours", "oracle": "RRT+Oracle"}
#: The paper's figures (Kuo, Katz, Barbu 2020, Tables I-III).
PAPER = {
    "concepts": {"rnn": {"two": .25, "five_six": .24}, "bow": {"two": .61, "five_six": .36},
                 "ours": {"two": .72, "five_six": .50}, "oracle": {"two": .64, "five_six": .49}},
    "generalisation": {"rnn": {"obstacles": .12, "cuplid": .08, "door": 0.0},
                       "bow": {"obstacles": .32, "cuplid": .08, "door": .35},
                       "ours": {"obstacles": .52, "cuplid": .16, "door": .30},
                       "oracle": {"obstacles": .52, "cuplid": .08, "door": .35}},
    "sentences": {"rnn": {"1": .17, "2": 0.0, "3": 0.0}, "bow": {"1": .40, "2": .12, "3": .06},
                  "ours": {"1": .58, "2": .33, "3": .10}, "oracle": {"1": .52, "2": .25, "3": .12}},
}
EVAL_PLAN_SEED = 1  #: the planner seed of every run (the episodes were verified with seed 0)


def _job(args):
    split, seed, index, planners, nodes, models = args
    from .planning import plan
    from .verify import verified_episode
    from . import _core

    ep, _ = verified_episode(split, seed, index)
    world = _core.World(ep["map"])
    out = {}
    for p in planners:
        r = plan(ep, p, nodes=nodes, seed=EVAL_PLAN_SEED, world=world, model=models.get(p))
        out[p] = bool(r.success)
    return out


def run_eval(experiment: str, planners: list[str], nodes: int | None, count: int, seed: int, workers: int = 1,
             models: dict | None = None, progress: bool = True) -> dict:
    from tqdm import tqdm

    if experiment not in EXPERIMENTS:
        raise ValueError(f"experiment: unknown experiment {experiment!r} (expected {', '.join(EXPERIMENTS)})")
    for p in planners:
        if p not in PLANNERS:
            raise ValueError(f"planners: unknown planner {p!r} (expected {', '.join(PLANNERS)})")
    spec = EXPERIMENTS[experiment]
    nodes = nodes or spec["nodes"]
    models = models or {}
    results = {p: {} for p in planners}
    for column, split in spec["columns"].items():
        jobs = [(split, seed, i, planners, nodes, models) for i in range(count)]
        bar = tqdm(total=count, desc=f"{experiment} {column}", disable=not progress, leave=False)
        runs = []
        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for r in pool.map(_job, jobs):
                    runs.append(r)
                    bar.update()
        else:
            for j in jobs:
                runs.append(_job(j))
                bar.update()
        bar.close()
        for p in planners:
            results[p][column] = {"success_rate": round(float(np.mean([r[p] for r in runs])), 3), "n": count}
    return {"experiment": experiment, "nodes": nodes, "seed": seed, "plan_seed": EVAL_PLAN_SEED, "results": results}


def format_table(res: dict) -> str:
    columns = list(EXPERIMENTS[res["experiment"]]["columns"])
    paper = PAPER[res["experiment"]]
    lines = [f"{res['experiment']} ({res['nodes']} nodes, episode seed {res['seed']}; paper in brackets)",
             "planner      " + "".join(f"{c:>18s}" for c in columns)]
    for p, cols in res["results"].items():
        cells = "".join(f"{cols[c]['success_rate']:>9.2f} ({paper[p][c]:.2f}) n={cols[c]['n']:<3d}"[:18].rjust(18)
                        for c in columns)
        lines.append(f"{NAMES[p]:<13s}" + cells)
    return "\n".join(lines)


def bar_plot(res: dict, path: str) -> None:
    """A bar plot PNG: one group per column, one bar per planner (paper's figure as a tick)."""
    from PIL import Image, ImageDraw

    columns = list(EXPERIMENTS[res["experiment"]]["columns"])
    planners = list(res["results"])
    colors = [(90, 90, 200), (200, 120, 40), (40, 160, 80), (120, 120, 120)]
    w, h, pad, bw = 120 + 60 * len(planners) * len(columns), 320, 40, 40
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    base = h - pad
    d.line([(pad, base), (w - 10, base)], fill="black")
    x = pad + 10
    for c in columns:
        d.text((x, base + 8), c, fill="black")
        for k, p in enumerate(planners):
            r = res["results"][p][c]["success_rate"]
            top = base - int(r * (h - 2 * pad))
            d.rectangle([x, top, x + bw - 8, base], fill=colors[k % len(colors)])
            ref = PAPER[res["experiment"]][p][c]
            ry = base - int(ref * (h - 2 * pad))
            d.line([(x - 2, ry), (x + bw - 6, ry)], fill="black", width=2)
            x += bw
        x += 30
    for k, p in enumerate(planners):
        d.rectangle([w - 110, 10 + 16 * k, w - 98, 22 + 16 * k], fill=colors[k % len(colors)])
        d.text((w - 92, 10 + 16 * k), NAMES[p], fill="black")
    from .render import save_png

    save_png(path, np.asarray(img))
