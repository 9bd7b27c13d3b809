"""The command line: outputs that work, and bad input as one line on stderr with exit status 2."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import obj, room
from PIL import Image

from langrrt.cli import main
from langrrt.render import encode_png

ROOT = Path(__file__).resolve().parents[2]


def decode_png(data: bytes) -> np.ndarray:
    import io

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def run(*args):
    return subprocess.run([sys.executable, "-m", "langrrt", *args], capture_output=True, text=True)


@pytest.fixture
def episode(tmp_path):
    path = tmp_path / "ep.json"
    m = room(obj(0, "block", 2.0, 2.0, size="big", color="red"), obj(1, "ball", 3.0, 3.0, color="blue"))
    path.write_text(json.dumps({"version": 1, "command": None, "map": m}))
    return path


def test_render_plain_writes_a_png_of_the_bare_map(episode, tmp_path):
    out = tmp_path / "r.png"
    r = run("render", "--episode", str(episode), "--out", str(out), "--px-per-m", "50", "--plain")
    assert r.returncode == 0, r.stderr
    img = decode_png(out.read_bytes())
    assert img.shape == (200, 200, 3)
    assert tuple(img[100, 100]) == (220, 30, 30)  # the red block at (2, 2)


def test_render_draws_a_path(episode, tmp_path):
    path = tmp_path / "path.json"
    path.write_text(json.dumps([[0.5, 0.505, 0], [3.5, 0.505, 0]]))
    out = tmp_path / "r.png"
    assert run("render", "--episode", str(episode), "--out", str(out), "--path", str(path),
               "--px-per-m", "100", "--plain").returncode == 0
    img = decode_png(out.read_bytes())
    assert tuple(img[349, 200]) == (20, 20, 160)  # the path along y = 0.505 (row 349.5)
    assert tuple(img[340, 200]) != (20, 20, 160)


@pytest.mark.parametrize("args, message", [
    (["render", "--episode", "/nonexistent.json", "--out", "x.png"], "no such episode file"),
    (["maps", "--split", "nope", "--count", "1", "--seed", "0", "--out", "x"], "invalid choice: 'nope'"),
    (["maps", "--split", "test", "--count", "0", "--seed", "0", "--out", "x"], "expected a count >= 1"),
    (["maps", "--split", "test", "--count", "1", "--seed", "-1", "--out", "x"], "expected a seed >= 0"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_bad_arguments_exit_2_with_one_line(args, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.png").exists()  # nothing written


@pytest.mark.parametrize("content, message", [
    ("{not json", "not valid JSON"),
    ('{"version": 1}', "map: missing field"),
    ('{"map": {"bounds": [0, 0, 4, 4]}}', "map.walls: missing field"),
    ('[1, 2]', "expected a JSON object"),
])
def test_bad_episodes_exit_2_naming_the_problem(content, message, tmp_path, capsys):
    ep = tmp_path / "bad.json"
    ep.write_text(content)
    out = tmp_path / "out.png"
    assert main(["render", "--episode", str(ep), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(ep) in err and err.count("\n") == 1
    assert not out.exists()


def test_bench_json_prints_every_figure():
    r = run("bench", "--json", "--quick")
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    for key in ("extensions_per_s", "python_box2d_extensions_per_s", "node_pipeline_per_s",
                "python_node_pipeline_per_s", "observations_per_s", "oracle_nodes_per_s"):
        assert res[key] > 0
    assert res["workload"]["cases_pushing"] > 0
    assert res["planner_overhead_vs_ompl_rrt"] > 0 and "python_guide_us_per_node" in res
    for key in ("node_eval_ms", "train_steps_per_s", "world_observations_per_s", "train_recurrent_steps_per_s",
                "patch_node_eval_ms", "patch_train_steps_per_s"):
        assert res[key] > 0, key
    assert "sparse CNN, fovea True, peak head" in res["scene_workload"]["model"]  # the shipped model's own figures
    if "plan_cpp_s" in res:  # (with the shipped model's export): RRT+Oracle's plan beside it
        assert res["plan_cpp_s_max"] >= res["plan_cpp_s"] > 0
        assert res["plan_oracle_s_max"] >= res["plan_oracle_s"] > 0
    if "scaling" in res:  # (with langrrt-plan built): the model beside both baselines at every size
        sc = res["scaling"]
        for planner in ("model", "oracle", "rrt"):
            x = sc[planner]
            assert len(x["ms_per_node"]) == len(x["peak_mb"]) == len(sc["nodes"]), planner
            assert min(x["ms_per_node"]) > 0 and min(x["peak_mb"]) > 10 and x["startup_s"] > 0, planner
            # the start-up beside libtorch's own initialisation (--help, the same run), and what is left the project's
            assert x["libtorch_startup_s"] > 0, planner
            assert x["own_startup_s"] == pytest.approx(x["startup_s"] - x["libtorch_startup_s"], abs=2e-4), planner
        assert sc["model"]["ms_per_node"][0] > sc["rrt"]["ms_per_node"][0]  # the network costs something
        from langrrt.evaluation.bench import format_bench

        text = format_bench(res)
        assert "start-up to the first node" in text and "libtorch's initialisation (langrrt-plan --help)" in text
        own = sc["model"]["own_startup_s"]
        assert f"{sc['model']['libtorch_startup_s']:.3f} + {own:.3f} s" in text


def test_demo_plans_a_bundled_episode(tmp_path):
    out = tmp_path / "demo.png"
    r = run("demo", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "RRT+Oracle: satisfied" in r.stdout and "command:" in r.stdout and "ours" in r.stdout
    img = decode_png(out.read_bytes())
    assert img.ndim == 3 and img.shape[1] > img.shape[0]  # before | after
    # and an episode where the network's verdict is the other one, drawn beside (or none found, said)
    other = [line for line in r.stdout.splitlines() if line.startswith("where ours ")]
    first = "): satisfied;" in next(line for line in r.stdout.splitlines() if line.startswith("ours ("))
    assert len(other) == 1 and other[0].startswith("where ours fails" if first else "where ours succeeds")
    assert ("wrote" in other[0]) == (tmp_path / "demo-other.png").exists()


def test_png_round_trip_and_bad_images():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (7, 11, 3), dtype=np.uint8)
    assert np.array_equal(decode_png(encode_png(img)), img)
    for bad in (img[:, :, :2], img.astype(np.float32), img[:, :, 0]):
        with pytest.raises(ValueError, match="image: expected"):
            encode_png(bad)


def test_eval_prints_the_table_and_json(tmp_path):
    plot = tmp_path / "bars.png"
    r = run("eval", "--experiment", "concepts", "--planners", "oracle", "--count", "2",
            "--seed", "5", "--json", "--plot", str(plot))
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["experiment"] == "concepts" and res["nodes"] == 500 and res["seed"] == 5
    assert set(res["results"]["oracle"]) == {"two", "five_six"}
    assert all(v["n"] == 2 and 0 <= v["success_rate"] <= 1 for v in res["results"]["oracle"].values())
    for v in res["results"]["oracle"].values():
        assert v["ci95"][0] <= v["success_rate"] <= v["ci95"][1] and v["tree_success_rate"] >= v["success_rate"]
        assert "median_nodes_to_success" in v
    with Image.open(plot) as im:  # matplotlib writes RGBA
        assert im.size[0] > 300 and im.size[1] > 200 and np.asarray(im).std() > 10
    r = run("eval", "--experiment", "concepts", "--planners", "ours", "--count", "1", "--seed", "5", "--json")
    assert r.returncode == 0, r.stderr
    for v in json.loads(r.stdout)["results"]["ours"].values():
        assert v["guide"] == "torchscript"  # make setup exported the default model: eval takes the C++ guide
        assert all("tree_success_rate" in e for e in v["per_verb"].values())
        assert v.get("tree_stop_auc") is None or 0.0 <= v["tree_stop_auc"] <= 1.0
    curve = tmp_path / "budgets.png"
    r = run("eval", "--experiment", "concepts", "--planners", "oracle", "--count", "2", "--seed", "5",
            "--budgets", "50,100", "--budget-plot", str(curve), "--json")
    assert r.returncode == 0, r.stderr
    cur = json.loads(r.stdout)
    assert cur["budgets"] == [50, 100, 500]
    for c, v in cur["results"]["oracle"].items():
        rates = v["budget_curve"]["success_rate"]
        assert rates == sorted(rates)  # RRT+Oracle only gains with a larger budget
        assert rates[-1] == v["success_rate"]
    assert res["results"]["oracle"]["two"]["success_rate"] == cur["results"]["oracle"]["two"]["success_rate"]
    with Image.open(curve) as im:
        assert im.size[0] > 300
    r = run("eval", "--experiment", "concepts", "--planners", "astar", "--count", "1")
    assert r.returncode == 2 and "unknown planner 'astar'" in r.stderr


@pytest.fixture(scope="module")
def commanded(tmp_path_factory):
    """An episode with a command, and what `langrrt plan --out` writes for it."""
    from langrrt.episodes.scenario import generate_episode

    folder = tmp_path_factory.mktemp("planned")
    ep = folder / "ep.json"
    ep.write_text(json.dumps(generate_episode("test-2", 7000, 0)))
    r = run("plan", "--episode", str(ep), "--planner", "oracle", "--nodes", "200", "--out", str(folder / "plan.json"))
    assert r.returncode == 0, r.stderr
    return ep, folder / "plan.json"


def test_judge_and_render_read_what_plan_writes(commanded, tmp_path):
    ep, planned = commanded
    result = json.loads(planned.read_text())
    assert len(result["states"]) == len(result["path"]) == len(result["moves"]) + 1
    assert result["states"][-1] == result["final_state"]
    r = run("judge", "--episode", str(ep), "--states", str(planned), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["satisfied"] == result["success"]
    # --state takes a plan result (its final state), a state, or {"states": [...]} (the last); --path a plan result.
    (tmp_path / "final.json").write_text(json.dumps(result["final_state"]))
    (tmp_path / "states.json").write_text(json.dumps({"states": result["states"]}))
    images = []
    for state in (planned, tmp_path / "final.json", tmp_path / "states.json"):
        out = tmp_path / f"{state.stem}.png"
        r = run("render", "--episode", str(ep), "--state", str(state), "--path", str(planned), "--out", str(out))
        assert r.returncode == 0, r.stderr
        images.append(decode_png(out.read_bytes()))
    assert all(np.array_equal(images[0], im) for im in images[1:])
    bare = tmp_path / "bare.png"
    assert run("render", "--episode", str(ep), "--out", str(bare)).returncode == 0
    assert not np.array_equal(decode_png(bare.read_bytes()), images[0])  # the path is drawn


@pytest.mark.parametrize("args, message", [
    (["judge", "--states", "{states}"], None),
    (["render", "--state", "{bad}", "--out", "{out}"], "{bad}: state.robot.pose: missing field"),
    (["render", "--path", "{bad}", "--out", "{out}"], "{bad}: path: expected a list of [x, y, ...] points"),
    (["judge", "--states", "{empty}"], "{empty}: expected a non-empty list of states"),
])
def test_bad_state_and_path_files_exit_2_naming_the_file(args, message, commanded, tmp_path, capsys):
    ep, planned = commanded
    files = {"states": str(planned), "bad": str(tmp_path / "bad.json"), "empty": str(tmp_path / "empty.json"),
             "out": str(tmp_path / "x.png")}
    (tmp_path / "bad.json").write_text('{"robot": {}}')
    (tmp_path / "empty.json").write_text('{"states": []}')
    code = main([args[0], "--episode", str(ep), *[a.format(**files) for a in args[1:]]])
    err = capsys.readouterr().err
    if message is None:
        assert code == 0
        return
    assert code == 2 and err.count("\n") == 1 and message.format(**files) in err, err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("command", [
    ["plan", "--planner", "ours"], ["explain", "--out", "x.png"], ["eval", "--experiment", "concepts"],
    ["diagnose", "--episodes", "eps"], ["export"],
])
def test_a_missing_model_folder_is_named_first(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    episode = [] if command[0] in ("eval", "diagnose", "export") else ["--episode", "missing.json"]
    assert main([command[0], *episode, "--model", "NODIR", *command[1:]]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: model: NODIR: no model.pt (no such folder)") and err.count("\n") == 1, err
    (tmp_path / "empty").mkdir()
    assert main([command[0], *episode, "--model", "empty", *command[1:]]) == 2
    assert capsys.readouterr().err.startswith("error: model: empty: no model.pt")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]  # nothing written


def test_the_end_of_a_path_is_drawn_faint_over_its_start():
    import langrrt
    from langrrt.render import render_start_end, render_state

    world = langrrt.World(room(obj(0, "block", 3.2, 3.3, size="big", color="red")))
    start = world.initial_state()
    end = start
    for _ in range(6):
        end = world.extend(end, (0.15, 0.0, 0.0)) or end
    assert end.robot_pose != start.robot_pose
    assert np.array_equal(render_start_end(world, start, start, px_per_m=50), render_state(world, start, px_per_m=50))
    both = render_start_end(world, start, end, px_per_m=50).astype(int)
    at_start, at_end = (render_state(world, s, px_per_m=50).astype(int) for s in (start, end))
    ends = np.abs(at_end - at_start).max(axis=2) > 60  # where the robot stands at the end and not at the start
    ends &= np.abs(at_start - at_start[0, 0]).max(axis=2) < 5  # over floor at the start
    assert ends.sum() > 20
    faint = both[ends]
    assert (np.abs(faint - at_start[ends]).max(axis=1) > 10).mean() > 0.9  # drawn: not the bare floor
    assert (np.abs(faint - at_end[ends]).max(axis=1) > 10).mean() > 0.3  # faint: much of it not as drawn at the end
    assert np.array_equal(both[~ends & (np.abs(at_end - at_start).max(axis=2) == 0)],
                          at_start[~ends & (np.abs(at_end - at_start).max(axis=2) == 0)])  # the rest is the start


def _subparsers():
    import argparse

    from langrrt.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_every_option_of_every_command_is_described_with_its_default():
    """--help describes every option (and argument) and shows each default, the way langrrt-plan
    --help does: a bare option fails here, naming it."""
    import argparse

    parser, commands = _subparsers()
    assert len(commands) >= 13
    bare, undefaulted = [], []
    for name, sub in [("langrrt", parser), *commands.items()]:
        text = " ".join(sub.format_help().split())
        for action in sub._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            flag = (action.option_strings or [action.dest])[-1]
            if not (action.help or "").strip():
                bare.append(f"{name} {flag}")
            elif (action.option_strings and not action.required
                  and action.default not in (None, False, argparse.SUPPRESS)):
                shown = sub._get_formatter()._get_help_string(action) % {"default": action.default}
                if "default" not in shown.lower() or " ".join(shown.split()) not in text:
                    undefaulted.append(f"{name} {flag}")
    assert not bare, f"options with no help: {bare}"
    assert not undefaulted, f"options whose default --help does not show: {undefaulted}"
    plan_help = " ".join(commands["plan"].format_help().split())
    assert "(default: oracle)" in plan_help and "(default: 500)" in plan_help  # what plan quietly used


@pytest.mark.parametrize("args, flag, name", [
    (["render", "--episode", "{ep}"], "--out", "x.png"),
    (["render", "--episode", "{ep}", "--plain"], "--out", "x.png"),
    (["plan", "--episode", "{ep}"], "--out", "r.json"),
    (["plan", "--episode", "{ep}"], "--render", "r.png"),
    (["explain", "--episode", "{ep}"], "--out", "x.png"),
    (["eval", "--experiment", "concepts", "--count", "1"], "--plot", "bars.png"),
    (["eval", "--experiment", "concepts", "--count", "1", "--budgets", "5"], "--budget-plot", "b.png"),
    (["eval", "--experiment", "concepts", "--count", "1"], "--ompl-log", "runs.log"),
    (["demo"], "--out", "demo.png"),
])
def test_an_output_file_in_a_missing_folder_is_an_error_and_nothing_is_written(args, flag, name, commanded, tmp_path,
                                                                                 capsys, monkeypatch):
    """A mistyped --out once made folders wherever it pointed (the file system's root included)."""
    ep, _ = commanded
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # (the demo makes a missing folder under the working directory: this one is not)
    missing = tmp_path / "no" / "such"
    assert main([a.format(ep=ep) for a in args] + [flag, f"{missing}/{name}"]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {flag}: {missing}/{name}: {missing}: no such folder (make it first)\n", err
    assert not (tmp_path / "no").exists() and not list(work.iterdir())


def test_the_demo_makes_a_missing_folder_under_the_working_directory_and_says_so(tmp_path, monkeypatch, capsys):
    from langrrt.cli import demo

    monkeypatch.chdir(tmp_path)
    said = []
    monkeypatch.setattr("langrrt.evaluation.demo.run_demo", lambda out, seed, made: said.append(made) or 0)
    assert main(["demo", "--out", "pictures/demo.png"]) == 0
    assert said == ["pictures/"] and (tmp_path / "pictures").is_dir()  # (the demo's wrote line says it)
    assert main(["demo", "--out", "pictures/demo.png"]) == 0 and said[-1] is None
    assert demo.run


def test_plain_rrt_says_it_has_no_stop_probability(commanded, capsys):
    ep, _ = commanded
    assert main(["plan", "--episode", str(ep), "--planner", "rrt", "--nodes", "50"]) == 0
    line = capsys.readouterr().out.splitlines()[1]
    assert line.startswith("rrt: not satisfied; 50 nodes in ") and "stop probability" not in line
    assert line.endswith("; plain RRT has no stop, so the path to its first node: 1 move"), line


def test_train_quiet_prints_no_epoch_lines(tmp_path):
    from conftest import demo_folder

    demos = demo_folder(tmp_path / "d", 4, 45)
    out = tmp_path / "m"
    r = run("train", "--data", str(demos), "--out", str(out), "--epochs-frames", "1", "--epochs-recurrent", "1",
            "--epochs2", "1", "--batch", "2", "--threads", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"wrote {out}/model.pt and {out}/training.json\n" and r.stderr == ""
    assert len(json.loads((out / "training.json").read_text())["epochs"]) == 3  # they are recorded, not printed


def test_eval_names_a_model_that_is_not_the_shipped_one_by_its_folder(tmp_path):
    from langrrt.evaluation.tables import format_table, planner_name

    model = tmp_path / "my-model"
    model.mkdir()
    (model / "model.pt").write_bytes((ROOT / "export" / "default" / "model.pt").read_bytes())
    r = run("eval", "--experiment", "concepts", "--planners", "oracle,ours", "--count", "1", "--model", str(model),
            "--json")
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["models"] == {"ours": str(model)}
    assert planner_name(res, "ours") == f"Ours ({model})" and planner_name(res, "oracle") == "RRT+Oracle"
    rows = [line.split("  ")[0] for line in format_table(res).splitlines()[3:5]]
    assert rows == ["RRT+Oracle", f"Ours ({model})"]
    del res["models"]  # the shipped models: as the paper's tables name them
    assert planner_name(res, "ours") == "Ours"
