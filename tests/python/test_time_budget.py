"""A time budget beside the node budget (issue 46, item 1): `seconds` in langrrt.plan and
_core.plan, `--seconds` in langrrt plan, langrrt eval and langrrt-plan, the OMPL log's time
limit. Whichever budget comes first ends the search and the result says which; where the nodes
bind, the tree is the one grown without a clock. Times are never asserted: a loaded machine only
grows fewer nodes in the same seconds, so the tests count nodes and read stopped_by."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import obj, room

import langrrt
from langrrt import _core
from langrrt.cli import main
from langrrt.evaluation.ompl_log import column_log

PLAN = Path(sys.executable).with_name("langrrt-plan")
EASY = {"version": 1, "tree": "(approach (red ball))",
        "map": room(obj(0, "ball", 2.2, 2.0, color="red"), obj(1, "block", 3.0, 3.0, color="blue"))}
#: A budget far beyond what 0.05 s grows (plain RRT: tens of thousands of nodes a second at most).
HUGE = 1_000_000
BAD = [0, -1, -0.5, math.nan, math.inf, 1e9]


@pytest.mark.parametrize("planner", ["rrt", "oracle", "ours"])
def test_a_time_budget_of_50_ms_ends_a_search_that_a_huge_node_budget_would_not(planner):
    r = langrrt.plan(EASY, planner, nodes=HUGE, seed=0, seconds=0.05)
    assert r.stopped_by == "seconds" and 1 <= r.nodes < HUGE
    assert r.to_json(langrrt.World(EASY["map"]))["stopped_by"] == "seconds"


@pytest.mark.parametrize("planner, nodes", [("rrt", 300), ("oracle", 300), ("ours", 40)])
def test_a_node_budget_reached_first_gives_the_tree_grown_without_a_time_budget(planner, nodes):
    plain = langrrt.plan(EASY, planner, nodes=nodes, seed=4)
    timed = langrrt.plan(EASY, planner, nodes=nodes, seed=4, seconds=600)
    assert plain.stopped_by == timed.stopped_by == "nodes" and timed.nodes == nodes
    assert (timed.tree, timed.path, timed.moves, timed.stop_prob) == (plain.tree, plain.path, plain.moves,
                                                                      plain.stop_prob)


def test_rnn_only_drives_within_the_time_budget_too():
    free = langrrt.plan(EASY, "rnn")
    cut = langrrt.plan(EASY, "rnn", seconds=1e-9)  # over before the first move
    assert free.stopped_by in ("solved", "steps", "blocked") and len(free.moves) > 0
    assert cut.stopped_by == "seconds" and cut.moves == []


@pytest.mark.parametrize("bad", BAD + ["abc", True])
def test_a_bad_time_budget_is_an_input_error_from_the_binding_and_the_api(bad):
    world = langrrt.World(EASY["map"])
    with pytest.raises(langrrt.InputError, match="^seconds: expected"):
        _core.plan(world, EASY["tree"], "oracle", 10, 0, bad)
    with pytest.raises(langrrt.InputError, match="^seconds: expected"):
        langrrt.plan(EASY, "oracle", nodes=10, seconds=bad)
    with pytest.raises(langrrt.InputError, match="^seconds: expected"):
        langrrt.plan(EASY, "rnn", seconds=bad)  # no tree, the same rule
    assert _core.plan(world, EASY["tree"], "oracle", 10, 0, None)["stopped_by"] == "nodes"  # None: no time budget


@pytest.fixture
def episode_file(tmp_path):
    path = tmp_path / "ep.json"
    path.write_text(json.dumps(EASY))
    return path


def test_langrrt_plan_takes_seconds_and_says_when_time_ended_the_search(episode_file, capsys):
    assert main(["plan", "--episode", str(episode_file), "--planner", "rrt", "--nodes", str(HUGE), "--seconds", "0.05",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["stopped_by"] == "seconds" and r["nodes"] < HUGE
    assert main(["plan", "--episode", str(episode_file), "--planner", "oracle", "--nodes", str(HUGE),
                 "--seconds", "0.05"]) == 0
    assert "(the time budget ran out first)" in capsys.readouterr().out
    assert main(["plan", "--episode", str(episode_file), "--planner", "oracle", "--nodes", "50", "--seconds", "600",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["stopped_by"] == "nodes"
    help_text = subprocess.run([sys.executable, "-m", "langrrt", "plan", "--help"], capture_output=True,
                               text=True).stdout
    assert "--seconds S" in help_text and "whichever of --nodes and --seconds comes first" in " ".join(help_text.split())


@pytest.mark.parametrize("command", ["plan", "eval"])
@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf", "abc", ""])
def test_a_bad_seconds_flag_is_one_line_and_exit_2(command, bad, episode_file, capsys):
    args = (["plan", "--episode", str(episode_file)] if command == "plan"
            else ["eval", "--experiment", "concepts", "--planners", "oracle", "--count", "1"])
    assert main(args + ["--seconds", bad]) == 2
    err = capsys.readouterr().err
    assert "argument --seconds: expected" in err and err.count("\n") == 1


@pytest.mark.skipif(not PLAN.exists(), reason="langrrt-plan is not built")
def test_the_standalone_planner_takes_seconds_as_langrrt_plan_does(episode_file):
    def run(*args):
        return subprocess.run([str(PLAN), "--episode", str(episode_file), "--planner", "oracle", *map(str, args)],
                              capture_output=True, text=True, timeout=120)

    r = run("--nodes", HUGE, "--seconds", 0.05, "--json")
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["stopped_by"] == "seconds" and got["nodes"] < HUGE
    assert "(the time budget ran out first)" in run("--nodes", HUGE, "--seconds", 0.05).stdout
    plain, timed = (json.loads(run("--nodes", 200, "--seed", 3, *extra, "--json").stdout)
                    for extra in ((), ("--seconds", 600)))
    assert timed["stopped_by"] == "nodes" and timed["nodes"] == 200
    assert (timed["path"], timed["moves"], timed["states"]) == (plain["path"], plain["moves"], plain["states"])
    for bad in ["0", "-1", "nan", "abc", "1e9", "2s"]:
        r = run("--seconds", bad)
        assert r.returncode == 2 and r.stderr.startswith("error: --seconds: expected"), (bad, r.stderr)
        assert r.stderr.count("\n") == 1 and r.stdout == ""
    assert "--seconds S" in subprocess.run([str(PLAN), "--help"], capture_output=True, text=True).stdout


def test_eval_takes_seconds_records_what_ended_each_plan_and_refuses_it_with_budgets(capsys):
    args = ["eval", "--experiment", "concepts", "--planners", "rrt,oracle", "--count", "1", "--seed", "5",
            "--nodes", str(HUGE), "--seconds", "0.05"]
    assert main(args + ["--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["seconds"] == 0.05 and res["nodes"] == HUGE
    for p in ("rrt", "oracle"):
        assert all(col["stopped_by_seconds"] == 1.0 for col in res["results"][p].values())
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"{HUGE} nodes or 0.05 s, whichever first" in out and "the share of plans the time budget ended" in out
    assert main(args + ["--budgets", "50,100"]) == 2
    assert "budgets: not with seconds" in capsys.readouterr().err
    assert main(["eval", "--all", "--seconds", "1"]) == 2
    assert "--seconds" in capsys.readouterr().err


def test_the_ompl_log_records_the_time_limit_and_which_runs_it_ended():
    runs = [{"oracle": {"success": s, "seconds": 0.05, "nodes": n, "iterations": n, "path_length": 1.0,
                        "first_success_nodes": None, "stopped_by": why}}
            for s, n, why in ((False, 812, "seconds"), (True, 500, "nodes"))]
    lines = column_log("concepts", "two", "test-2", runs, {"oracle": "RRT+Oracle"}, 500, 5, 1, 0.0, 1.0,
                       time_limit=0.05).split("\n")
    assert "0.05 seconds per run" in lines and "time_limit = 0.05" in lines
    props = lines[lines.index("8 properties for each run") + 1:][:8]
    runs_at = lines.index("2 runs") + 1
    reached = props.index("time limit reached BOOLEAN")
    assert [row.split("; ")[reached] for row in lines[runs_at:runs_at + 2]] == ["1", "0"]
    without = column_log("concepts", "two", "test-2", runs, {"oracle": "RRT+Oracle"}, 500, 5, 1, 0.0, 1.0)
    assert "0 seconds per run" in without.split("\n") and "time_limit" not in without
    with pytest.raises(langrrt.InputError, match="time limit"):
        _core.benchmark_log("x", "", {}, 1, math.nan, 0.0, 0, 0.0, 0.0, [("p", {}, [])])
