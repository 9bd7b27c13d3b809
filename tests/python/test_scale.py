"""Beyond one machine (issue: scale): Ray as a backend of `maps`, `demos` and `eval` gives what the
local pool gives, to the byte; a Ray run killed part way resumes; a missing Ray is a one-line
error; `eval --ompl-log` writes OMPL's benchmark log format, parsed back here by its grammar."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import langrrt
from langrrt.episodes.files import write_demos, write_maps
from langrrt.evaluation.ompl_log import column_log_path
from langrrt.evaluation.tables import run_eval

ray = pytest.importorskip("ray", reason="the ray extra (make setup installs it)")
MODEL = str(Path(__file__).resolve().parents[2] / "export" / "default")
EVAL = dict(experiment="concepts", planners=["ours", "oracle"], nodes=200, count=3, seed=31)


@pytest.fixture(scope="module")
def local_ray():
    from langrrt.parallel import _ray

    _ray(2, None)  # one local instance for the module: the commands join it
    yield
    ray.shutdown()


def _files(folder: Path) -> dict:
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir()) if f.is_file()}


def test_maps_and_demos_on_ray_are_the_local_files_byte_for_byte(local_ray, tmp_path):
    for write, split, count in ((write_maps, "test-56", 4), (write_demos, "train", 3)):
        write(split, count, 41, tmp_path / "local", progress=False, workers=1)
        written, kept = write(split, count, 41, tmp_path / "ray", progress=False, workers=2, backend="ray")
        assert (written, kept) == (count, 0)
    local, on_ray = _files(tmp_path / "local"), _files(tmp_path / "ray")
    assert len(local) == 7 and local == on_ray


def test_demonstrations_from_a_model_on_ray_are_the_local_ones(local_ray, tmp_path):
    from langrrt.models.dagger import write_model_demos

    a = write_model_demos(MODEL, "train", 2, 43, tmp_path / "local", progress=False)
    b = write_model_demos(MODEL, "train", 2, 43, tmp_path / "ray", progress=False, workers=2, backend="ray")
    assert a == b and _files(tmp_path / "local") == _files(tmp_path / "ray")
    assert sum(name.endswith(".done") for name in _files(tmp_path / "ray")) == 2


@pytest.fixture(scope="module")
def local_eval(tmp_path_factory):
    """EVAL on the local backend, one process, with its OMPL logs."""
    folder = tmp_path_factory.mktemp("eval")
    res = run_eval(**EVAL, progress=False, results_dir=folder / "results", ompl_log=folder / "runs.log")
    res.pop("results_dir")
    return res, folder


def test_eval_on_ray_gives_the_local_json(local_ray, local_eval, tmp_path):
    res = run_eval(**EVAL, workers=2, progress=False, backend="ray")
    assert res == local_eval[0]


def test_a_killed_ray_evaluation_resumes_to_the_same_results(tmp_path):
    args = [sys.executable, "-m", "langrrt", "eval", "--experiment", "concepts", "--planners", "ours,oracle",
            "--nodes", "200", "--count", "4", "--seed", "33", "--backend", "ray", "--workers", "2",
            "--results", str(tmp_path / "results"), "--json"]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    finished = lambda: sorted(tmp_path.glob("results/*/*-*.json"))  # noqa: E731
    deadline = time.monotonic() + 300
    while not finished() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    still_running = p.poll() is None
    os.killpg(p.pid, signal.SIGKILL)  # the driver and the Ray instance it started
    p.wait()
    assert still_running and 1 <= len(finished()) < 8, "the kill must land part way"
    again = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    resumed = json.loads(again.stdout)
    resumed.pop("results_dir")
    whole = run_eval("concepts", ["ours", "oracle"], 200, 4, 33, progress=False)
    assert resumed == whole and len(finished()) == 8


def test_a_missing_ray_is_a_one_line_error_naming_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(langrrt.InputError, match=r"langrrt\[ray\]"):
        write_maps("test-2", 1, 1, tmp_path, progress=False, backend="ray")
    assert not list(tmp_path.iterdir())  # nothing written
    code = ("import sys; sys.modules['ray'] = None; from langrrt.cli import main; "
            f"sys.exit(main(['maps', '--split', 'test-2', '--count', '1', '--seed', '1', '--out', {str(tmp_path)!r}, "
            "'--backend', 'ray']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "pip install 'langrrt[ray]'" in r.stderr


def test_an_unknown_backend_is_refused():
    from langrrt.parallel import run_tasks

    with pytest.raises(langrrt.InputError, match="unknown backend 'dask'"):
        run_tasks(print, [1], lambda k, r: None, backend="dask")


def _read_ompl_log(text: str) -> dict:
    """A benchmark log read by the grammar in OMPL's benchmark documentation (its EBNF): the
    preamble, then every planner's common properties, run properties and runs."""
    lines = iter(text.split("\n"))
    line = next(lines)
    log = {}
    if " version " in line:
        log["version"] = line
        line = next(lines)
    assert line.startswith("Experiment "), line
    log["experiment"] = line[len("Experiment "):]
    line = next(lines)
    log["parameters"] = {}
    if line.endswith(" experiment properties"):
        for _ in range(int(line.split()[0])):
            name, value = next(lines).rsplit(" = ", 1)
            log["parameters"][name] = value
        line = next(lines)
    assert line.startswith("Running on "), line
    assert next(lines).startswith("Starting at ")

    def multi_line() -> str:
        assert next(lines) == "<<<|"
        body = []
        for s in lines:
            if s == "|>>>":
                return "\n".join(body)
            body.append(s)
        raise AssertionError("unterminated <<<| block")

    log["setup"] = multi_line()
    line = next(lines)
    if line == "<<<|":  # cpuinfo (optional)
        lines = iter(["<<<|", *lines])
        log["cpuinfo"] = multi_line()
        line = next(lines)
    assert line.endswith(" is the random seed")
    log["seed"] = int(line.split()[0])
    assert next(lines).endswith(" seconds per run") and next(lines).endswith(" MB per run")
    line = next(lines)
    if line.endswith(" runs per planner"):
        log["runs_per_planner"] = int(line.split()[0])
        line = next(lines)
    assert line.endswith(" seconds spent to collect the data")
    line = next(lines)
    if line.endswith(" enum type"):
        for _ in range(int(line.split()[0])):
            assert "|" in next(lines)
        line = next(lines)
    assert line.endswith(" planners")
    log["planners"] = {}
    for _ in range(int(line.split()[0])):
        name = next(lines)
        n_common = next(lines)
        assert n_common.endswith(" common properties")
        common = dict(next(lines).split(" = ", 1) for _ in range(int(n_common.split()[0])))
        n_props = next(lines)
        assert n_props.endswith(" properties for each run")
        props = [next(lines) for _ in range(int(n_props.split()[0]))]
        assert all(p.rsplit(" ", 1)[1] in ("BOOLEAN", "INTEGER", "REAL", "ENUM") for p in props), props
        n_runs = next(lines)
        assert n_runs.endswith(" runs")
        runs = []
        for _ in range(int(n_runs.split()[0])):
            cells = next(lines).split("; ")
            assert cells[-1] == "" and len(cells) == len(props) + 1
            runs.append({p: (float(c) if c else None) for p, c in zip(props, cells)})
        assert next(lines) == "."
        log["planners"][name] = {"common": common, "runs": runs}
    assert next(lines, "") == ""
    return log


def test_the_ompl_log_parses_back_to_the_evaluation(local_eval):
    res, folder = local_eval
    names = {"ours": "geometric_Ours", "oracle": "geometric_RRT+Oracle"}
    columns = ["two", "five_six"]
    assert column_log_path(folder / "runs.log", "two", columns).name == "runs.two.log"
    for column in columns:
        log = _read_ompl_log(column_log_path(folder / "runs.log", column, columns).read_text())
        assert log["experiment"] == f"langrrt_concepts_{column}" and log["seed"] == 1
        assert log["parameters"]["episode seed INTEGER"] == "31" and log["runs_per_planner"] == 3
        assert set(log["planners"]) == set(names.values())
        per_episode = [json.loads((next((folder / "results").iterdir()) / f"{column}-{i}.json").read_text())
                       for i in range(3)]
        for p, name in names.items():
            entry = log["planners"][name]
            assert entry["common"]["node_budget"] == "200"
            runs = entry["runs"]
            assert [r["solved BOOLEAN"] for r in runs] == [float(e[p]["success"]) for e in per_episode]
            assert sum(r["solved BOOLEAN"] for r in runs) / 3 == pytest.approx(res["results"][p][column]["success_rate"],
                                                                              abs=1e-3)
            assert [r["graph states INTEGER"] for r in runs] == [e[p]["nodes"] for e in per_episode]
            assert all(0 < r["graph states INTEGER"] <= 200 and r["time REAL"] > 0 and r["solution length REAL"] >= 0
                       for r in runs)
            assert all(r["status ENUM"] == (6 if r["solved BOOLEAN"] else 4) for r in runs)


def test_the_ompl_log_is_refused_a_name_with_spaces():
    with pytest.raises(langrrt.InputError, match="one word"):
        langrrt._core.benchmark_log("two words", "", {}, 1, 0.0, 0.0, 0, 0.0, 0.0, [("p", {}, [])])


def test_maps_join_a_running_cluster_by_its_address(tmp_path):
    """`ray start --head` (as on a cluster's head machine), then `--ray-address` on the command."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = open(tmp_path / "head.log", "w")
    head = subprocess.Popen([str(Path(sys.executable).parent / "ray"), "start", "--head", "--block", "--port", str(port),
                             "--num-cpus", "2", "--include-dashboard=false", "--disable-usage-stats"],
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while "Ray runtime started" not in (tmp_path / "head.log").read_text():
            assert head.poll() is None and time.monotonic() < deadline, (tmp_path / "head.log").read_text()[-2000:]
            time.sleep(0.2)
        args = ["maps", "--split", "test-2", "--count", "3", "--seed", "5", "--quiet"]
        r = subprocess.run([sys.executable, "-m", "langrrt", *args, "--out", str(tmp_path / "ray"), "--backend", "ray",
                            "--ray-address", f"127.0.0.1:{port}"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
    finally:
        os.killpg(head.pid, signal.SIGKILL)  # the head and its daemons (a SIGTERM's clean stop takes 30 s)
        head.wait()
        log.close()
    write_maps("test-2", 3, 5, tmp_path / "local", progress=False)
    assert _files(tmp_path / "ray") == _files(tmp_path / "local") and len(_files(tmp_path / "local")) == 3


def test_an_ompl_log_that_cannot_be_written_is_refused_before_the_evaluation(tmp_path):
    r = subprocess.run([sys.executable, "-m", "langrrt", "eval", "--experiment", "concepts", "--planners", "oracle",
                        "--count", "1", "--results", str(tmp_path / "results"), "--ompl-log", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip() == f"error: --ompl-log: cannot write {tmp_path}"
    assert not (tmp_path / "results").exists()
