"""The scripted regression suite: every planner's outcome on the fixed episodes matches its golden,
and a moved outcome fails naming the episode and the field (python -m langrrt.evaluation.regress)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("langrrt._torch", reason="built without libtorch (LANGRRT_WITH_TORCH=OFF)")

SUITE = Path(__file__).resolve().parents[1] / "regression"


def _regress(*args):
    return subprocess.run([sys.executable, "-m", "langrrt.evaluation.regress", *args], capture_output=True, text=True, timeout=900)


def test_every_planner_on_the_suite_matches_its_golden_outcomes():
    r = _regress()
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no outcome changed" in r.stdout
    golden = json.loads((SUITE / "golden.json").read_text())
    episodes = {p.stem for p in (SUITE / "episodes").glob("*.json")}
    assert set(golden) == episodes and len(episodes) >= 20
    assert all(set(row) == {"rrt", "oracle", "python", "langrrt-plan"} for row in golden.values())
    # The C++ guide and the Python guide grow the same trees: their goldens agree.
    assert all(row["python"] == row["langrrt-plan"] for row in golden.values())


def test_a_moved_outcome_fails_naming_the_episode_and_field_and_bless_puts_it_back(tmp_path):
    golden = tmp_path / "golden.json"
    shutil.copy(SUITE / "golden.json", golden)
    data = json.loads(golden.read_text())
    true_nodes = data["touch"]["oracle"]["nodes"]
    data["touch"]["oracle"]["nodes"] = true_nodes + 1
    golden.write_text(json.dumps(data))
    r = _regress("--golden", str(golden), "--only", "touch", "--planners", "rrt,oracle")
    assert r.returncode == 1
    assert f"regression: touch oracle: nodes is {true_nodes}, golden {true_nodes + 1}" in r.stderr
    r = _regress("--golden", str(golden), "--only", "touch", "--planners", "oracle", "--bless")
    assert r.returncode == 0 and "1 outcome(s) changed" in r.stdout and "touch" in r.stdout
    assert json.loads(golden.read_text())["touch"]["oracle"]["nodes"] == true_nodes
    assert json.loads(golden.read_text())["touch"]["rrt"] == data["touch"]["rrt"]  # the rest untouched
