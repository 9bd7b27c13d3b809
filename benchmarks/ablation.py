"""Ablations of the learned planner on the same episodes: each of the network's uses in the planner
taken out in turn, and any other trained models beside the default.

    python benchmarks/ablation.py --count 100 --seed 7000 --workers 2 [--model NAME=DIR ...] [--json-out F]

Rows (every one on the same verified episodes, planner seed 1, 500 nodes):
- ours: the default model as trained and used;
- no proposal: the planner never draws a move from the network's proposal (confidence 0), so
  every move is RRT's; the selection weight q and the stop probability are the network's;
- no q: every node has q = 1, so selection is plain RRT's; proposals and stop are the network's;
- any `--model NAME=DIR`: another trained model (for example, one trained without a lever), used
  as the default is.
RRT+Oracle and plain RRT on the same episodes are printed beside them.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

COLUMNS = {"two": "test-2", "five_six": "test-56"}
VARIANTS = ("ours", "no proposal", "no q")


def _wrapped(inner, variant: str):
    import langrrt

    class Ablated(langrrt.Guide):
        """The model's guide with one of its outputs replaced."""

        def __init__(self):
            super().__init__()
            self.needs_observation = inner.needs_observation

        def evaluate(self, queries):
            out = []
            for state, stop, q, conf, proposal in inner.evaluate(queries):
                if variant == "no proposal":
                    conf = 0.0
                elif variant == "no q":
                    q = 1.0
                out.append((state, stop, q, conf, proposal))
            return out

    return Ablated()


def _job(args):
    split, seed, index, models, nodes = args
    import torch

    import langrrt

    torch.set_num_threads(1)  # two workers on two cores: more threads only spin-wait
    from langrrt import _core
    from langrrt.episodes.verify import verified_episode
    from langrrt.language.tree import parse_sexpr
    from langrrt.models.guide import SceneModelGuide
    from langrrt.planning.plan import default_model, load_cached

    ep, _ = verified_episode(split, seed, index)
    world = _core.World(ep["map"])
    out = {"verb": parse_sexpr(ep["tree"]).clauses[0].word}
    for name in ("oracle", "rrt"):
        r = langrrt.plan(ep, name, nodes=nodes, seed=1, world=world)
        out[name] = (bool(r.success), r.first_success_nodes is not None)
    net = load_cached(default_model("ours"))
    for v in VARIANTS:
        guide = SceneModelGuide(net, ep["tree"], world)
        r = langrrt.plan(ep, guide=guide if v == "ours" else _wrapped(guide, v), nodes=nodes, seed=1, world=world)
        out[v] = (bool(r.success), r.first_success_nodes is not None)
    for name, folder in models.items():
        r = langrrt.plan(ep, "ours", nodes=nodes, seed=1, world=world, model=folder)
        out[name] = (bool(r.success), r.first_success_nodes is not None)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--count", type=int, default=100)
    p.add_argument("--seed", type=int, default=7000)
    p.add_argument("--nodes", type=int, default=500)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--model", action="append", default=[], help="NAME=DIR: another trained model as a row")
    p.add_argument("--json-out")
    a = p.parse_args(argv)
    models = dict(m.split("=", 1) for m in a.model)
    rows = ["oracle", "rrt", *VARIANTS, *models]
    results = {r: {} for r in rows}
    for column, split in COLUMNS.items():
        jobs = [(split, a.seed, i, models, a.nodes) for i in range(a.count)]
        with ProcessPoolExecutor(max_workers=a.workers) as pool:
            runs = list(pool.map(_job, jobs))
        for r in rows:
            verbs: dict = {}
            for x in runs:
                verbs.setdefault(x["verb"], []).append(x[r][0])
            results[r][column] = {"success_rate": round(sum(x[r][0] for x in runs) / len(runs), 3),
                                  "tree_success_rate": round(sum(x[r][1] for x in runs) / len(runs), 3),
                                  "n": len(runs),
                                  "per_verb": {v: round(sum(o) / len(o), 3) for v, o in sorted(verbs.items())}}
    print(f"episode seed {a.seed}, {a.nodes} nodes, plan seed 1; success (tree success)")
    for r in rows:
        print(f"{r:16s}" + "".join(f"  {c}: {v['success_rate']:.3f} ({v['tree_success_rate']:.3f})"
                                   for c, v in results[r].items()))
    if a.json_out:
        Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json_out).write_text(json.dumps({"seed": a.seed, "nodes": a.nodes, "models": models,
                                                "results": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
