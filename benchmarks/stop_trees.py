"""Whether the stop probability's read-out, fitted on the planner's own tree nodes rather than on
demonstration frames, picks the returned node better. The learned planners' trees hold a node that
completes the command more often than RRT+Oracle's, but the stop returns another node in ~40% of
them: its read-out (one row of the head's linear layer) was fitted on demonstration frames, and a
tree's nodes are mostly states no demonstration visits.

    python benchmarks/stop_trees.py collect --split train --seed 8800 --count 300 --out out/stop-trees/train-8800.pt
    python benchmarks/stop_trees.py collect --split test-2 --seed 5000 --count 100 --out out/stop-trees/dev2-5000.pt
    python benchmarks/stop_trees.py collect --split test-56 --seed 5000 --count 100 --out out/stop-trees/dev56-5000.pt
    python benchmarks/stop_trees.py fit --train out/stop-trees/train-8800.pt \
        --dev out/stop-trees/dev2-5000.pt out/stop-trees/dev56-5000.pt [--per-verb]

(and the same two collections at seed 5001, the second development set of docs/experiments.md).

`collect` plans each episode with the shipped model through the Python guide (500 nodes, plan seed
1) and keeps every node's head input, its stop probability and whether it completes the command
(the oracle, as `record_nodes` gives it). On one-clause commands the stop never steers the tree
(it only chooses the returned node), so a new read-out can be judged on the same trees exactly:
`fit` fits the stop row on the training trees and prints, on the dev trees, the returned success
and the within-tree AUC per verb for the shipped row and the fitted one, beside the tree success
(the best any read-out could do on these trees). Nothing here changes a model.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np

from langrrt.io import write_atomic
from langrrt.planning.defaults import DEFAULT_NODES, DEFAULTS


def collect(split: str, seed: int, count: int, nodes: int, out: Path, model: str | None) -> None:
    import torch
    from tqdm import tqdm

    import langrrt
    from langrrt import _core
    from langrrt.episodes.verify import verified_episode
    from langrrt.language.tree import parse_sexpr
    from langrrt.models.guide import SceneModelGuide
    from langrrt.planning.plan import default_model, load_cached

    torch.set_num_threads(1)
    model = model or default_model("ours")
    net = load_cached(model)
    rows: list[torch.Tensor] = []
    net.head.linear.register_forward_hook(lambda m, inp, outp: rows.append(inp[0].detach().clone()))
    trees = []
    for i in tqdm(range(count), desc=f"{split} {seed}", unit="episode"):
        ep, _ = verified_episode(split, seed, i)
        clauses = parse_sexpr(ep["tree"]).clauses
        if len(clauses) != 1:
            continue
        world = _core.World(ep["map"])
        rows.clear()
        r = langrrt.plan(ep, guide=SceneModelGuide(net, ep["tree"], world), world=world, nodes=nodes, seed=1,
                         record_nodes=True)
        x = torch.cat(rows)
        if x.shape[0] != len(r.node_stops):
            raise SystemExit(f"episode {i}: {x.shape[0]} head rows for {len(r.node_stops)} nodes")
        trees.append({"index": i, "verb": clauses[0].word, "x": x,
                      "stop": torch.tensor(r.node_stops), "done": torch.tensor(r.node_completes, dtype=torch.bool),
                      "success": bool(r.success)})
    buf = io.BytesIO()
    torch.save({"split": split, "seed": seed, "nodes": nodes, "model": model, "trees": trees}, buf)
    write_atomic(out, buf.getvalue())
    print(f"wrote {out}: {len(trees)} trees")


def returned_completes(stop, done) -> bool:
    """Whether the planner's returned node completes (LangRRT::bestNodeWithin, one clause), from
    every node's stop *probability*: the start if it passes the threshold, else the highest stop
    among the rest, the earliest on ties."""
    if stop[0] >= DEFAULTS["stop_threshold"] or len(stop) == 1:
        return bool(done[0])
    return bool(done[1 + int(np.argmax(stop[1:]))])


def probabilities(logits) -> np.ndarray:
    """Stop logits (float32, as the head computes them) -> the probabilities the guides hand the
    planner (a sigmoid in double: models/guide.py, TorchGuide::evaluate)."""
    z = np.asarray(logits, dtype=np.float32).astype(np.float64)
    return np.where(z > -700, 1.0 / (1.0 + np.exp(-np.maximum(z, -700))), 0.0)


def report(trees, stops_of, name: str) -> dict:
    """Per verb, over `trees`: the returned success with the stops `stops_of(tree)` gives, the
    tree success (what any read-out could reach) and the within-tree AUC."""
    from langrrt.evaluation.tables import tree_stop_auc

    per_verb: dict[str, dict[str, list]] = {}
    for t in trees:
        s = stops_of(t)
        v = per_verb.setdefault(t["verb"], {"returned": [], "tree": [], "auc": []})
        v["returned"].append(returned_completes(s, t["done"].numpy()))
        v["tree"].append(bool(t["done"].any()))
        a = tree_stop_auc(list(map(float, s)), t["done"].tolist())
        if a is not None:
            v["auc"].append(a)
    out = {verb: {k: round(float(np.mean(x)), 3) if x else None for k, x in v.items()} | {"n": len(v["returned"])}
           for verb, v in sorted(per_verb.items())}
    allr = [r for v in per_verb.values() for r in v["returned"]]
    allt = [r for v in per_verb.values() for r in v["tree"]]
    out["all"] = {"returned": round(float(np.mean(allr)), 3), "tree": round(float(np.mean(allt)), 3), "n": len(allr)}
    print(name, json.dumps(out))
    return out


def fit(train_paths, dev_paths, listwise: float, bce: float, l2: float, steps: int, save: Path | None,
        per_verb: bool = False) -> None:
    import torch

    torch.set_num_threads(1)
    from langrrt.models.head import STOP_ROW
    from langrrt.planning.plan import default_model, load_cached

    files = [torch.load(p) for p in list(train_paths) + list(dev_paths)]
    models = {f.get("model") or default_model("ours") for f in files}
    if len(models) != 1:
        raise SystemExit(f"stop_trees: the trees come from different models: {sorted(models)}")
    net = load_cached(models.pop())
    w0 = net.head.linear.weight[STOP_ROW].detach().clone()
    b0 = net.head.linear.bias[STOP_ROW].detach().clone()
    train = [t for f in files[:len(train_paths)] for t in f["trees"]]
    dev = [t for f in files[len(train_paths):] for t in f["trees"]]
    # The shipped row reproduces the recorded stops (the hook saw the head's true input), and from
    # them the offline choice of node gives the planner's own verdict on every tree.
    err = max(float(np.abs(probabilities((t["x"] @ w0 + b0).numpy()) - t["stop"].numpy()).max()) for t in train + dev)
    agree = sum(returned_completes(probabilities((t["x"] @ w0 + b0).numpy()), t["done"].numpy()) == t["success"]
                for t in train + dev)
    print(f"check: the shipped row's stops vs the recorded ones, max |diff| {err:.2e}; the planner's verdict "
          f"reproduced on {agree} of {len(train) + len(dev)} trees")
    # Standardise the inputs for the optimiser; the fitted row is mapped back to raw inputs.
    allx = torch.cat([t["x"] for t in train])
    mu, sd = allx.mean(0), allx.std(0).clamp_min(1e-3)
    verbs = sorted({t["verb"] for t in train + dev}) if per_verb else ["*"]
    row = {v: i for i, v in enumerate(verbs)}

    def key(t):
        return row[t["verb"]] if per_verb else 0

    w = torch.nn.Parameter((w0 * sd).repeat(len(verbs), 1))
    b = torch.nn.Parameter((b0 + (w0 * mu).sum()).repeat(len(verbs)))
    ws = w.detach().clone()
    xs = [((t["x"] - mu) / sd, t["done"], key(t)) for t in train]
    ranked = [(x[1:], d[1:], k) for x, d, k in xs if d[1:].any() and not d[1:].all()]
    opt = torch.optim.Adam([w, b], lr=0.02)
    for step in range(steps):
        opt.zero_grad()
        loss = l2 * ((w - ws) ** 2).sum() / len(verbs)
        if listwise:
            lw = 0.0
            for x, d, k in ranked:  # -log of the softmax mass on the completing nodes
                z = x @ w[k] + b[k]
                lw = lw - (torch.logsumexp(z[d], 0) - torch.logsumexp(z, 0))
            loss = loss + listwise * lw / max(len(ranked), 1)
        if bce:
            lb = 0.0
            for x, d, k in xs:  # each tree's completing and other nodes weighed alike
                z = x @ w[k] + b[k]
                df = d.float()
                pos, neg = df.sum().clamp_min(1), (1 - df).sum().clamp_min(1)
                weight = df / pos + (1 - df) / neg
                bce_each = torch.nn.functional.binary_cross_entropy_with_logits(z, df, reduction="none")
                lb = lb + (bce_each * weight).sum() / 2
            loss = loss + bce * lb / len(xs)
        loss.backward()
        opt.step()
        if step % 50 == 0 or step == steps - 1:
            print(f"step {step}: loss {float(loss.detach()):.4f}")
    w_raw = (w / sd).detach()
    b_raw = (b - (w / sd * mu).sum(1)).detach()

    def shipped(t):
        return probabilities((t["x"] @ w0 + b0).numpy())

    def fitted(t):
        return probabilities((t["x"] @ w_raw[key(t)] + b_raw[key(t)]).numpy())

    for name, trees in (("train", train), ("dev", dev)):
        report(trees, shipped, f"{name} shipped:")
        report(trees, fitted, f"{name} fitted: ")
    # The same trees either way, so the change is paired: how many dev trees each way.
    before = [returned_completes(shipped(t), t["done"].numpy()) for t in dev]
    after = [returned_completes(fitted(t), t["done"].numpy()) for t in dev]
    gained = sum(a and not b for a, b in zip(after, before))
    lost = sum(b and not a for a, b in zip(after, before))
    print(f"dev: {gained} trees now return a completing node, {lost} no longer do (of {len(dev)})")
    # What the rows weigh: the distance to the root map's centroid and to its peak (head.py's
    # inputs: hidden, the centroid's 4 bearing terms, proprioception, fovea, the peak's 4).
    fov = net.head.fovea
    h = net.head.linear.in_features - 6 - fov - (4 if net.head.reads_peak else 0)
    rows = {"shipped": w0} | {v: w_raw[i] for i, v in enumerate(verbs)}
    if net.head.reads_peak:
        centroid_dist, peak_dist = h + 2, h + 6 + fov + 2
        print("weight on the distance to the centroid / the peak: " +
              ", ".join(f"{k} {float(w[centroid_dist]):+.2f} / {float(w[peak_dist]):+.2f}" for k, w in rows.items()))
    for name, stops_of in (("shipped", shipped), ("fitted", fitted)):
        s = np.concatenate([stops_of(t) for t in dev])
        d = np.concatenate([t["done"].numpy() for t in dev])
        past = s >= DEFAULTS["stop_threshold"]
        print(f"dev {name}: nodes past the threshold: completing {np.mean(past[d]):.3f}, "
              f"the rest {np.mean(past[~d]):.3f}")
    if save is not None:
        torch.save({"weight": w_raw, "bias": b_raw, "verbs": verbs}, save)
        print(f"wrote {save}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--split", required=True)
    c.add_argument("--seed", type=int, required=True)
    c.add_argument("--count", type=int, default=100)
    c.add_argument("--nodes", type=int, default=DEFAULT_NODES)
    c.add_argument("--model", default=None)
    c.add_argument("--out", type=Path, required=True)
    f = sub.add_parser("fit")
    f.add_argument("--train", type=Path, nargs="+", required=True)
    f.add_argument("--dev", type=Path, nargs="+", required=True)
    f.add_argument("--listwise", type=float, default=1.0)
    f.add_argument("--bce", type=float, default=0.0)
    f.add_argument("--l2", type=float, default=0.3, help="the pull towards the shipped row")
    f.add_argument("--steps", type=int, default=300)
    f.add_argument("--save", type=Path, default=None)
    f.add_argument("--per-verb", action="store_true", help="a stop row per verb (the root word's own)")
    a = p.parse_args(argv)
    if a.cmd == "collect":
        collect(a.split, a.seed, a.count, a.nodes, a.out, a.model)
    else:
        fit(a.train, a.dev, a.listwise, a.bce, a.l2, a.steps, a.save, a.per_verb)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
