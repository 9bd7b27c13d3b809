"""The stop fitted on planner trees (models/stop_trees.py): trees grown on the train split with
the head's inputs at every node, and a fit that moves the stop parameters alone and ranks each
tree's completing nodes higher."""

import pytest
import torch

from langrrt.models.network import SceneNet
from langrrt.models.stop_trees import collect_trees, fit_stop, stop_logits, stop_parameters


@pytest.mark.parametrize("stop", ["linear", "gated"])
def test_the_stop_logits_from_the_head_inputs_are_the_heads_own(stop):
    torch.manual_seed(0)
    net = SceneNet(readout="peak", stop=stop).eval()
    head = net.head
    with torch.no_grad():
        for name, p in head.named_parameters():
            if "stop_gate" in name:
                p.normal_(0.0, 0.3)
    seen = []
    hook = head.linear.register_forward_hook(lambda m, inp, out: seen.append(inp[0]))
    h, at, prop, peak = torch.randn(4, 64), torch.randn(4, 2), torch.randn(4, 2), torch.randn(4, 2)
    out = head(h, at, prop, None, peak)
    hook.remove()
    hidden = head.linear.in_features - 6 - (4 if head.reads_peak else 0)
    assert torch.allclose(stop_logits(stop_parameters(head), seen[0], hidden), out[3], atol=1e-5)


def test_the_fit_ranks_the_completing_nodes_higher_and_moves_only_the_stop():
    torch.manual_seed(1)
    net = SceneNet(readout="peak", stop="gated").eval()
    n_in = net.head.linear.in_features
    trees = []
    for _ in range(12):  # a node completes where its input 70 (a distance) is large
        x = torch.randn(40, n_in)
        trees.append({"verb": "leave", "x": x, "done": x[:, 70] > 0.5})
    before = {k: v.clone() for k, v in net.state_dict().items()}
    r = fit_stop(net, trees)
    assert r["ranked_trees"] == 12 and r["tree_stop_auc_after"] > max(r["tree_stop_auc_before"], 0.8)
    changed = {k for k, v in net.state_dict().items() if not torch.equal(v, before[k])}
    assert changed and changed <= {"head.linear.weight", "head.linear.bias", "head.stop_gate.weight",
                                   "head.stop_gate.bias", "head.stop_read.weight"}
    assert torch.equal(net.head.linear.weight[:9], before["head.linear.weight"][:9])  # the other rows kept


def test_trees_are_grown_on_the_train_split_with_one_head_input_per_node():
    torch.manual_seed(2)
    net = SceneNet(readout="peak").eval()
    trees = collect_trees(net, 3, nodes=25, progress=False)
    assert trees and all(t["x"].shape == (len(t["done"]), net.head.linear.in_features) for t in trees)
    assert all(len(t["done"]) <= 25 for t in trees)


def test_a_bow_model_has_no_shared_stop_to_fit():
    with pytest.raises(ValueError, match="compositional"):
        fit_stop(SceneNet("bow"), [])
