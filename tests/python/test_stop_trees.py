"""benchmarks/stop_trees.py: the stop read-out judged offline on the planner's own trees."""

import re
import subprocess
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "stop_trees.py"
sys.path.insert(0, str(SCRIPT.parent))
from stop_trees import probabilities, returned_completes  # noqa: E402


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=300)


def test_the_offline_choice_of_node_is_the_planners_and_the_rows_are_the_heads_input(tmp_path):
    out = tmp_path / "trees.pt"
    r = _run("collect", "--split", "test-2", "--seed", 5000, "--count", 3, "--nodes", 60, "--out", out)
    assert r.returncode == 0, r.stderr
    trees = torch.load(out)["trees"]
    assert len(trees) == 3
    for t in trees:
        assert t["x"].shape[0] == len(t["stop"]) == len(t["done"]) == 60
        # The planner's verdict on its returned path is what the offline rule picks from the same stops.
        assert returned_completes(t["stop"].numpy(), t["done"].numpy()) == t["success"]
    r = _run("fit", "--train", out, "--dev", out, "--steps", 2)
    assert r.returncode == 0, r.stderr
    diff = float(re.search(r"max \|diff\| ([0-9.e+-]+)", r.stdout).group(1))
    assert diff < 1e-5  # the recorded rows reproduce the shipped head's stops
    assert "the planner's verdict reproduced on 6 of 6 trees" in r.stdout  # (train and dev: the same 3)
    assert re.search(r"dev: \d+ trees now return a completing node, \d+ no longer do \(of 3\)", r.stdout)


def test_the_returned_node_rule():
    # The start only when it passes the threshold; else the highest stop among the rest, the earliest on ties.
    assert returned_completes([0.6, 0.9], [True, False]) is True
    assert returned_completes([0.4, 0.9, 0.9], [True, False, True]) is False
    assert returned_completes([0.4, 0.2, 0.9], [False, False, True]) is True
    # A start logit of 0.3 is a probability of 0.57, past the threshold: the rule reads probabilities.
    assert returned_completes(probabilities([0.3, 5.0]), [True, False]) is True
