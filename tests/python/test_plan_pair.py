"""benchmarks/plan_pair.py: two langrrt-plan builds paired on the same episodes."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from langrrt.evaluation.bench import plan_executable

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "plan_pair.py"
EXE = plan_executable()


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=300)


@pytest.mark.skipif(EXE is None, reason="langrrt-plan is not built")
def test_a_build_paired_with_itself_grows_the_same_trees(tmp_path):
    side = f"{EXE}:{ROOT / 'export' / 'default'}"
    out = tmp_path / "pair.json"
    r = _run("--a", side, "--b", side, "--count", 2, "--nodes", 30, "--rounds", 1, "--startup-runs", 1,
             "--json-out", out)
    assert r.returncode == 0, r.stderr
    got = json.loads(out.read_text())
    assert got["same_trees"] == "2 of 2" and got["episodes"] == 2 and got["nodes"] == 30
    assert got["plan_ratio_a_over_b"] > 0 and set(got["startup_s"]) == {"a", "b"}
    assert "plan_ratio_a_over_b: " in r.stdout


def test_a_bad_side_is_named_with_status_2(tmp_path):
    r = _run("--a", tmp_path / "nothing:export/default", "--b", "x:y")
    assert r.returncode == 2 and "no such program" in r.stderr
    r = _run("--a", "no-colon", "--b", "x:y")
    assert r.returncode == 2 and "expected BINARY:MODEL" in r.stderr


@pytest.mark.skipif(EXE is None, reason="langrrt-plan is not built")
def test_a_side_that_fails_to_plan_is_named_in_one_line(tmp_path):
    r = _run("--a", f"{EXE}:{tmp_path}", "--b", f"{EXE}:{tmp_path}", "--count", 1, "--nodes", 5, "--rounds", 1,
             "--startup-runs", 1)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ") and r.stdout == ""
