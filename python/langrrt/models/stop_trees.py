"""The stop fitted on the states the planner asks it about (issue 45, item 2).

The stop stage of `langrrt train` fits the head's stop on demonstration frames, but a planner's
tree is mostly states no demonstration visits, and the stop only ever chooses among a tree's
nodes. So after it, `langrrt train --stop-trees N` grows N trees with the model on the *train*
split's maps (one clause each, the planner's own settings, plan seed 1), labels every node with
the world's oracle (does it complete the command), and fits the head's stop parameters alone (the
stop row of its linear layer, and a gated stop's gate and read-out) so that each tree's completing
nodes rank above the rest, over the nodes after the start (what the planner chooses among): the
softmax mass on the completing nodes (the returned node), plus each node's cross-entropy with a
tree's completing and other nodes weighed alike (the whole ranking), with a pull towards the
starting weights. Never a test map.

On one-clause commands the stop does not steer the tree's growth (it only picks the returned
node), so the fitted stop is judged on the very trees it would have returned from.
"""

from __future__ import annotations

import torch
from torch import Tensor

#: The train-split seed of the trees the stop is fitted on (the demonstrations are seed 1's).
STOP_TREES_SEED = 8800
#: Adam steps, learning rate and the pull towards the starting weights of the fit.
STOP_TREES_STEPS, STOP_TREES_LR, STOP_TREES_L2 = 300, 0.03, 0.1


def stop_parameters(head) -> dict[str, Tensor]:
    """The head's stop parameters by name: its linear layer's stop row and bias, and a gated
    stop's gate and read-out."""
    from .head import STOP_ROW

    out = {"row": head.linear.weight[STOP_ROW].detach().clone(), "bias": head.linear.bias[STOP_ROW].detach().clone()}
    if getattr(head, "gated", False):
        for name in ("stop_gate.weight", "stop_gate.bias", "stop_read.weight"):
            mod, attr = name.split(".")
            out[name] = getattr(getattr(head, mod), attr).detach().clone()
    return out


def stop_logits(params: dict[str, Tensor], x: Tensor, hidden: int) -> Tensor:
    """The head's stop logit from its linear layer's inputs x (N, in), as CentroidHead.forward
    computes it, with the stop parameters `params`."""
    z = x @ params["row"] + params["bias"]
    if "stop_gate.weight" in params:
        gate = x[:, :hidden] @ params["stop_gate.weight"].T + params["stop_gate.bias"]
        z = z + (gate * (x[:, hidden:] @ params["stop_read.weight"].T)).sum(1)
    return z


def collect_trees(net, count: int, seed: int = STOP_TREES_SEED, nodes: int | None = None,
                  progress: bool = True) -> list[dict]:
    """`count` train-split episodes planned with `net` through the Python guide: for each
    one-clause one, every node's head input x and whether the oracle says it completes."""
    from tqdm import tqdm

    from .. import _core
    from ..episodes.verify import verified_episode
    from ..language.tree import parse_sexpr
    from ..planning.defaults import DEFAULT_NODES
    from ..planning.plan import plan
    from .guide import SceneModelGuide

    rows: list[Tensor] = []
    hook = net.head.linear.register_forward_hook(lambda m, inp, outp: rows.append(inp[0].detach().clone()))
    trees = []
    try:
        with torch.no_grad():
            for i in tqdm(range(count), desc="stop trees", unit="tree", disable=not progress):
                ep, _ = verified_episode("train", seed, i)
                clauses = parse_sexpr(ep["tree"]).clauses
                if len(clauses) != 1:
                    continue
                world = _core.World(ep["map"])
                rows.clear()
                r = plan(ep, guide=SceneModelGuide(net, ep["tree"], world), world=world, nodes=nodes or DEFAULT_NODES,
                         seed=1, record_nodes=True)
                x = torch.cat(rows)
                if x.shape[0] != len(r.node_completes):  # (one head row per node: the guide's contract)
                    raise RuntimeError(f"stop trees: episode {i}: {x.shape[0]} head rows for {len(r.node_completes)} nodes")
                trees.append({"verb": clauses[0].word, "x": x, "done": torch.tensor(r.node_completes, dtype=torch.bool)})
    finally:
        hook.remove()
    return trees


def fit_stop(net, trees: list[dict], steps: int = STOP_TREES_STEPS, lr: float = STOP_TREES_LR,
             l2: float = STOP_TREES_L2) -> dict:
    """Fit the head's stop parameters on `trees` (collect_trees), in place; returns what the
    record keeps: the trees used and the within-tree AUC before and after, on them."""
    from .diagnostics import stop_auc

    if net.arch != "compositional":
        raise ValueError("stop trees: a compositional model's shared head (BoW's heads are each word's)")
    head = net.head
    hidden = head.linear.in_features - 6 - head.fovea - (4 if head.reads_peak else 0)
    start = stop_parameters(head)
    params: dict[str, Tensor] = {k: torch.nn.Parameter(v.clone()) for k, v in start.items()}
    # Trees whose nodes after the start both complete and do not: what the ranking can learn from.
    ranked = [(t["x"][1:], t["done"][1:]) for t in trees if t["done"][1:].any() and not t["done"][1:].all()]

    def aucs(p) -> float | None:
        with torch.no_grad():
            got = [stop_auc(stop_logits(p, x, hidden).tolist(), d.tolist()) for x, d in ranked]
        a = [float(v) for v in got if v is not None]
        return round(sum(a) / len(a), 4) if a else None

    before = aucs(start)
    if ranked:
        opt = torch.optim.Adam(list(params.values()), lr=lr)
        for _ in range(steps):
            opt.zero_grad()
            loss = torch.zeros(())
            for k in params:
                loss = loss + l2 * ((params[k] - start[k]) ** 2).sum()
            for x, d in ranked:
                z = stop_logits(params, x, hidden)
                listwise = -(torch.logsumexp(z[d], 0) - torch.logsumexp(z, 0))
                df = d.float()  # and each node classified, a tree's completing and other nodes weighed alike
                weight = df / df.sum() + (1 - df) / (1 - df).sum()
                bce = (torch.nn.functional.binary_cross_entropy_with_logits(z, df, reduction="none") * weight).sum() / 2
                loss = loss + (listwise + bce) / len(ranked)
            loss.backward()
            opt.step()
    from .head import STOP_ROW

    with torch.no_grad():
        head.linear.weight[STOP_ROW].copy_(params["row"])
        head.linear.bias[STOP_ROW].copy_(params["bias"])
        for name in ("stop_gate.weight", "stop_gate.bias", "stop_read.weight"):
            if name in params:
                mod, attr = name.split(".")
                getattr(getattr(head, mod), attr).copy_(params[name])
    return {"trees": len(trees), "ranked_trees": len(ranked), "tree_stop_auc_before": before,
            "tree_stop_auc_after": aucs({k: v.detach() for k, v in params.items()})}
