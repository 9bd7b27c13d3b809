"""The command line: outputs that work, and bad input as one line on stderr with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import obj, room
from PIL import Image

from langrrt.cli import main
from langrrt.render import encode_png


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


def test_render_writes_a_png_of_the_map(episode, tmp_path):
    out = tmp_path / "r.png"
    r = run("render", "--episode", str(episode), "--out", str(out), "--px-per-m", "50")
    assert r.returncode == 0, r.stderr
    img = decode_png(out.read_bytes())
    assert img.shape == (200, 200, 3)
    assert tuple(img[100, 100]) == (220, 30, 30)  # the red block at (2, 2)


def test_render_draws_a_path(episode, tmp_path):
    path = tmp_path / "path.json"
    path.write_text(json.dumps([[0.5, 0.505, 0], [3.5, 0.505, 0]]))
    out = tmp_path / "r.png"
    assert run("render", "--episode", str(episode), "--out", str(out), "--path", str(path),
               "--px-per-m", "100").returncode == 0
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
    for key in ("node_eval_ms", "train_steps_per_s", "world_observations_per_s", "train_steps_per_s_egocentric",
                "node_eval_ms_egocentric"):
        assert res[key] > 0, key


def test_demo_plans_a_bundled_episode(tmp_path):
    out = tmp_path / "demo.png"
    r = run("demo", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "RRT+Oracle: satisfied" in r.stdout and "command:" in r.stdout and "ours" in r.stdout
    img = decode_png(out.read_bytes())
    assert img.ndim == 3 and img.shape[1] > img.shape[0]  # before | after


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
