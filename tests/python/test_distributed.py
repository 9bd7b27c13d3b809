"""Data-parallel training (issue: scale): a step on two gloo ranks is the step one process takes
on the union of their shards; a two-rank torchrun training runs, and its checkpoint resumes with
another number of ranks."""

import json
import subprocess
import sys

import pytest
import torch

from langrrt.episodes.files import write_demos
from langrrt.models.data import load_scene_demos
from langrrt.models.distributed import Ranks, spawn
from langrrt.models.network import SceneNet
from langrrt.models.train import SceneTrainConfig, train_step


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demos")
    write_demos("train", 7, 51, folder, progress=False)  # odd: the shards differ in size
    return folder


def one_step_each_stage(ranks: Ranks, folder: str) -> dict:
    """A frames step, then a recurrent one, from the same initial weights; the weights after.
    Plain SGD: Adam's first step is lr * sign(gradient), and some gradients are zero in exact
    arithmetic (a softmax's shared bias) and float noise of either sign here, which any change in
    summation order (a batch split in two) flips; SGD moves a weight by lr * its gradient."""
    torch.set_num_threads(1)
    demos = load_scene_demos(folder)
    torch.manual_seed(0)
    net = SceneNet()
    cfg = SceneTrainConfig(cnn_precision="fp32")  # (bfloat16 rounds differently at another batch size)
    opt = torch.optim.SGD(net.parameters(), lr=0.05)
    losses = [train_step(net, opt, demos, stage, cfg, ranks) for stage in ("frames", "recurrent")]
    return {"weights": {k: v.clone() for k, v in net.state_dict().items()}, "losses": losses}


def test_a_two_rank_step_is_the_single_process_step_on_the_union(demos):
    single = one_step_each_stage(Ranks(), str(demos))
    ddp = spawn(one_step_each_stage, 2, str(demos))
    for (a_loss, a_n), (b_loss, b_n) in zip(single["losses"], ddp["losses"]):
        assert a_n == b_n and a_loss == pytest.approx(b_loss, rel=1e-5)
    start = SceneNet()
    moved = 0
    for k, w in single["weights"].items():
        assert torch.allclose(w, ddp["weights"][k], rtol=0, atol=1e-6), k
        moved += not torch.equal(w, start.state_dict()[k])
    assert moved > 10  # the step changed the network


def _train(args, nproc):
    launcher = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", str(nproc),
                "-m", "langrrt"] if nproc > 1 else [sys.executable, "-m", "langrrt"]
    r = subprocess.run(launcher + ["train", *map(str, args)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def test_a_torchrun_training_runs_on_two_ranks_and_resumes_on_one(demos, tmp_path):
    out = tmp_path / "m"
    common = ["--data", demos, "--out", out, "--epochs-frames", "1", "--epochs-recurrent", "0", "--batch", "4",
              "--threads", "1", "--quiet"]
    r = _train(common + ["--epochs2", "1"], 2)
    assert r.stdout.count("wrote ") == 1  # rank 0 alone reports and writes
    record = json.loads((out / "training.json").read_text())
    assert record["world_size"] == 2 and [e["stage"] for e in record["epochs"]] == ["frames", "stop"]
    assert (out / "checkpoint.pt").exists() and (out / "model.pt").exists()
    first = torch.load(out / "model.pt", weights_only=True)["model"]
    _train(common + ["--epochs2", "2", "--resume"], 1)  # one more stop epoch, from the two ranks' checkpoint
    record = json.loads((out / "training.json").read_text())
    assert record["resumed"][-1]["world_size"] == 1
    assert [e["stage"] for e in record["epochs"]] == ["frames", "stop", "stop"]
    again = torch.load(out / "model.pt", weights_only=True)["model"]
    assert any(not torch.equal(first[k], again[k]) for k in first)
