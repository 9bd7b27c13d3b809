"""Real kills: `langrrt maps`, `demos`, `train` and `eval` killed with SIGKILL part-way (at a
seeded fraction of an uninterrupted run's time), then run again with the same arguments (train:
`--resume`), give what an uninterrupted run gives, and leave no partial file behind."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

RNG = np.random.default_rng(14)


def _run(args, check=True):
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "langrrt", *map(str, args)], capture_output=True, text=True, timeout=600)
    if check:
        assert r.returncode == 0, r.stderr
    return r, time.perf_counter() - t0


def _killed(args, after: float) -> bool:
    """Starts the command, SIGKILLs it after `after` seconds; whether it was still running."""
    p = subprocess.Popen([sys.executable, "-m", "langrrt", *map(str, args)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        p.wait(timeout=after)
        return False
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGKILL)
        p.wait()
        return True


def _kill_and_rerun(make_args, rerun_extra=()):
    """An uninterrupted run, then a run killed part-way and run again; their outputs' folders."""
    whole, seconds = make_args("whole"), None
    _, seconds = _run(whole)
    args = make_args("killed")
    for attempt in range(3):  # a kill at 30-70% of the run's time; a later one if it finished first
        if _killed(args, seconds * float(RNG.uniform(0.3, 0.7)) / (attempt + 1)):
            break
    else:
        pytest.fail("the run always finished before the kill")
    _run(list(args) + list(rerun_extra))


def _files(folder):
    return {f.relative_to(folder).as_posix(): f.read_bytes() for f in sorted(folder.rglob("*")) if f.is_file()}


def _no_partials(folder):
    return [f.name for f in folder.rglob("*") if f.name.startswith(".") or f.name.endswith((".tmp", ".part"))]


@pytest.mark.parametrize("command", ["maps", "demos"])
def test_killed_maps_and_demos_finish_byte_identical(command, tmp_path):
    extra = ["--split", "test-2"] if command == "maps" else ["--split", "train"]

    def make(name):
        return [command, *extra, "--count", "8", "--seed", "21", "--out", tmp_path / name, "--quiet"]

    _kill_and_rerun(make)
    assert _files(tmp_path / "whole") == _files(tmp_path / "killed") and len(_files(tmp_path / "whole")) >= 8
    assert not _no_partials(tmp_path / "killed")


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demos")
    _run(["demos", "--split", "train", "--count", "10", "--seed", "22", "--out", folder, "--quiet"])
    return folder


def test_killed_training_resumes_to_the_same_weights(demos, tmp_path):
    def make(name):
        return ["train", "--data", demos, "--out", tmp_path / name, "--epochs-frames", "3", "--epochs-recurrent", "2",
                "--epochs2", "2", "--threads", "1", "--quiet", "--seed", "3"]

    _kill_and_rerun(make, rerun_extra=["--resume"])
    whole = torch.load(tmp_path / "whole" / "model.pt", weights_only=True)["model"]
    killed = torch.load(tmp_path / "killed" / "model.pt", weights_only=True)["model"]
    assert whole.keys() == killed.keys() and all(torch.equal(whole[k], killed[k]) for k in whole)
    assert not _no_partials(tmp_path / "killed")


def test_killed_evaluation_resumes_to_the_same_results(tmp_path):
    def make(name):
        return ["eval", "--experiment", "concepts", "--planners", "ours,oracle", "--count", "6", "--seed", "23",
                "--results", tmp_path / name, "--json"]

    _kill_and_rerun(make)
    outs = []
    for name in ("whole", "killed"):
        r, _ = _run(make(name))  # everything finished: read back from the results folder
        res = json.loads(r.stdout)
        res.pop("results_dir")
        outs.append(res)
    assert outs[0] == outs[1]
    assert not _no_partials(tmp_path / "killed")
