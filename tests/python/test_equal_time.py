"""`langrrt eval --equal-time`: from one command, every planner given the planning time Ours takes
at the node budget (the median over the column's episodes, measured in the same run), the table
between its markers in experiments.md and the success-against-seconds figure."""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from langrrt.evaluation.equal_time import TIME_MULTIPLES
from langrrt.evaluation.tables import marked

MARKER = "table:concepts-equal-time"


def _eval(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "langrrt", "eval", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_every_planner_gets_the_median_planning_time_of_ours_and_the_table_and_figure_are_written(tmp_path):
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "experiments.md").write_text(f"# Experiments\n\n<!-- {MARKER} -->\nan old table\n<!-- /{MARKER} -->\n\nafter\n")
    results = tmp_path / "results"
    r = _eval("--experiment", "concepts", "--equal-time", "--count", 2, "--nodes", 20, "--seed", 7000, "--docs", docs,
              "--results", results, "--json")
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["reference"] == {"planner": "ours", "nodes": 20} and set(res["columns"]) == {"two", "five_six"}
    # The reference's planning times as its runs recorded them (the results folder: the run at 20
    # nodes with no time budget), and the budget their median.
    reference = [json.loads(p.read_text()) for p in results.glob("*/setting.json")]
    folder = next(p.parent for p, s in zip(results.glob("*/setting.json"), reference)
                  if s["nodes"] == 20 and "seconds" not in s)
    for column, col in res["columns"].items():
        stored = [json.loads((folder / f"{column}-{i}.json").read_text())["ours"]["seconds"] for i in range(2)]
        assert col["reference_seconds"] == stored
        assert col["seconds"] == pytest.approx(float(np.median(stored)), rel=1e-9)
        for p in ("rnn", "bow", "ours", "oracle"):  # each given that budget, recorded with its outcome
            assert res["results"][p][column]["seconds"] == pytest.approx(col["seconds"], rel=1e-6), p
            assert res["results"][p][column]["n"] == res["nodes_results"][p][column]["n"] == 2
        assert res["nodes_results"]["ours"][column] == col["reference"]  # and at equal nodes, the run that measured it
        assert [pt["multiple"] for pt in col["curve"]] == list(TIME_MULTIPLES)
        for pt in col["curve"]:  # the figure's points: every planner, Ours too, at each multiple of the budget
            assert pt["seconds"] == pytest.approx(pt["multiple"] * col["seconds"], rel=1e-6)
            assert set(pt["results"]) == {"rnn", "bow", "ours", "oracle"}
    text = (docs / "experiments.md").read_text()
    table = marked(text, MARKER)
    assert "an old table" not in table and text.endswith("after\n")  # replaced between its markers, the rest kept
    for name in ("RNN-Only", "BoW", "Ours", "RRT+Oracle"):
        assert f"| {name}" in table, name
    assert f"two {res['columns']['two']['seconds']:.3f} s" in table and "K = 2 episodes per column" in table
    with Image.open(docs / "concepts-equal-time.png") as im:
        assert im.size[0] > 400 and im.size[1] > 200


@pytest.mark.parametrize("flags, message", [
    (["--experiment", "concepts", "--equal-time", "--budgets", "50,100"], "--equal-time: gives every planner"),
    (["--experiment", "concepts", "--equal-time", "--seconds", "0.1"], "--equal-time: gives every planner"),
    (["--equal-time"], "--equal-time: needs --experiment"),
    (["--experiment", "paraphrases", "--equal-time", "--count", "1"], "not for paraphrases"),
])
def test_equal_time_refuses_what_it_cannot_do_in_one_line(flags, message, tmp_path):
    r = _eval(*flags, "--docs", tmp_path, timeout=120)
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written
