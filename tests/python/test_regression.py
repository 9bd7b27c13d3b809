"""The scripted regression suite (python -m langrrt.evaluation.regress): it passes on this machine
and on another kernel path (the stand-in for another CPU), and it fails, naming what moved, on each
real change: a perturbed weight, a changed planner parameter, world constant or oracle threshold."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("langrrt._torch", reason="built without libtorch (LANGRRT_WITH_TORCH=OFF)")

SUITE = Path(__file__).resolve().parents[1] / "regression"
ROOT = SUITE.parents[1]


def _regress(*args, env=None):
    return subprocess.run([sys.executable, "-m", "langrrt.evaluation.regress", *args], capture_output=True, text=True,
                          timeout=900, env={**os.environ, **(env or {})})


def test_every_planner_on_the_suite_matches_its_golden_outcomes():
    r = _regress()
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no outcome changed" in r.stdout
    golden = json.loads((SUITE / "golden.json").read_text())
    network = json.loads((SUITE / "network.json").read_text())
    episodes = {p.stem for p in (SUITE / "episodes").glob("*.json")}
    assert set(golden["exact"]) == set(golden["learned"]) == episodes and len(episodes) >= 20
    assert set(network) == episodes | {"lexicon"}
    assert all(set(row) == {"rrt", "oracle"} and all("tree_sha" in o for o in row.values())
               for row in golden["exact"].values())
    lexicon = json.loads((ROOT / "export" / "default" / "torchscript" / "manifest.json").read_text())["lexicon"]
    assert set(golden["weights"]) == {"cnn", "fovea", "head"} | {f"words.{e['word']}_{e['arity']}" for e in lexicon}


def test_the_suite_passes_on_another_kernel_path_as_on_another_cpu():
    # ATen's scalar code instead of AVX2, oneDNN at SSE4.1, MKL's own dispatch: each changes the
    # learned trees' last bits on its own, as a different CPU does.
    r = _regress(env={"ATEN_CPU_CAPABILITY": "default", "ONEDNN_MAX_CPU_ISA": "SSE41", "MKL_CBWR": "AUTO"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no outcome changed" in r.stdout


def test_a_moved_outcome_fails_naming_the_episode_and_field_and_bless_puts_it_back(tmp_path):
    golden = tmp_path / "golden.json"
    shutil.copy(SUITE / "golden.json", golden)
    data = json.loads(golden.read_text())
    true_nodes = data["exact"]["touch"]["oracle"]["nodes"]
    data["exact"]["touch"]["oracle"]["nodes"] = true_nodes + 1
    golden.write_text(json.dumps(data))
    r = _regress("--golden", str(golden), "--only", "touch", "--planners", "rrt,oracle", "--no-network")
    assert r.returncode == 1
    assert f"regression: touch oracle: nodes is {true_nodes}, golden {true_nodes + 1}" in r.stderr
    r = _regress("--golden", str(golden), "--only", "touch", "--planners", "oracle", "--no-network", "--bless")
    assert r.returncode == 0 and "1 outcome(s) changed" in r.stdout and "touch" in r.stdout
    blessed = json.loads(golden.read_text())
    assert blessed["exact"]["touch"]["oracle"]["nodes"] == true_nodes
    assert blessed["exact"]["touch"]["rrt"] == data["exact"]["touch"]["rrt"]  # the rest untouched
    assert blessed["learned"] == data["learned"] and blessed["weights"] == data["weights"]


def test_learned_plans_may_differ_on_a_few_episodes_but_not_on_more(tmp_path):
    from langrrt.evaluation import regress

    golden = json.loads((SUITE / "golden.json").read_text())["learned"]
    assert all(set(row) == set(regress.LEARNED) for row in golden.values())  # a golden per learned guide
    now = {ep: {p: dict(o) for p, o in row.items()} for ep, row in golden.items()}
    eps = sorted(now)
    for ep in eps[:regress.LEARNED_FLIPS]:  # as much as a CPU's rounding may flip
        now[ep]["python"]["success"] = not now[ep]["python"]["success"]
    assert regress.learned_changes(golden, now) == []
    now[eps[regress.LEARNED_FLIPS]]["python"]["stop_prob"] += 2 * regress.STOP_TOLERANCE
    moved = regress.learned_changes(golden, now)
    assert [m[0] for m in moved] == eps[:regress.LEARNED_FLIPS + 1] and {m[1] for m in moved} == {"python"}
    assert moved[-1][2] == "stop_prob"


def test_each_learned_guide_is_held_to_its_own_golden():
    # The C++ guide's own arithmetic grows its own trees: a golden of its own, its flips counted apart.
    from langrrt.evaluation import regress

    o = {"success": False, "stop_prob": 0.2}
    eps = [f"ep{i}" for i in range(regress.LEARNED_FLIPS + 3)]
    golden = {ep: {"python": dict(o), "langrrt-plan": {**o, "success": i % 2 == 0}} for i, ep in enumerate(eps)}
    now = {ep: {p: dict(g) for p, g in row.items()} for ep, row in golden.items()}
    assert regress.learned_changes(golden, now) == []
    for ep in eps[:regress.LEARNED_FLIPS]:  # each guide up to its allowance
        now[ep]["python"]["success"] = True
        now[ep]["langrrt-plan"]["stop_prob"] = 0.9
    assert regress.learned_changes(golden, now) == []
    now[eps[-1]]["langrrt-plan"]["success"] = not now[eps[-1]]["langrrt-plan"]["success"]
    moved = regress.learned_changes(golden, now)
    assert {m[1] for m in moved} == {"langrrt-plan"} and [m[0] for m in moved] == eps[:regress.LEARNED_FLIPS] + [eps[-1]]
    assert moved[-1][2:] == ("success", golden[eps[-1]]["langrrt-plan"]["success"], now[eps[-1]]["langrrt-plan"]["success"])


def _perturbed_model(tmp_path, name, rel=1e-3):
    """A copy of the shipped model with one parameter tensor scaled by 1 + rel * N(0, 1), exported."""
    import torch

    from langrrt.models.export import export_model
    from langrrt.planning.plan import default_model

    model = tmp_path / "model"
    model.mkdir()
    ck = torch.load(Path(default_model("ours")) / "model.pt", map_location="cpu", weights_only=True)
    w = ck["model"][name]
    noise = torch.from_numpy(np.random.default_rng(3).standard_normal(tuple(w.shape)).astype(np.float32))
    ck["model"][name] = w * (1 + rel * noise)
    torch.save(ck, model / "model.pt")
    export_model(model, model / "torchscript")
    return model


@pytest.mark.parametrize("name", ["cnn.mix.weight", "words.approach_1.cell.weight_ih", "head.linear.weight"])
def test_a_weight_perturbed_by_a_thousandth_moves_the_network_outputs(tmp_path, name):
    model = _perturbed_model(tmp_path, name)
    r = _regress("--planners", "rrt", "--model", str(model))
    assert r.returncode == 1, r.stdout
    module = name.rsplit(".", 2)[0] if name.startswith("words") else name.split(".")[0]
    assert f"regression: model.pt weights: {module} is" in r.stderr
    assert "network/modules" in r.stdout or "network/guide" in r.stdout  # the outputs, not only the digest


def test_a_weight_change_below_the_cpus_rounding_still_fails_through_the_digest(tmp_path):
    model = _perturbed_model(tmp_path, "words.red_1.from_hidden.bias")
    r = _regress("--planners", "rrt", "--model", str(model))
    assert r.returncode == 1
    assert "regression: model.pt weights: words.red_1 is" in r.stderr


@pytest.mark.parametrize("change", [["--param", "gripper_toggle_probability=0.31"],  # a planner parameter
                                    ["--set", "friction=0.41"],  # a world constant
                                    ["--set", "approach_distance=0.31"]])  # an oracle threshold
def test_the_exact_goldens_fail_on_a_changed_parameter_constant_or_threshold(change):
    r = _regress("--planners", "rrt,oracle", "--no-network", *change)
    assert r.returncode == 1, r.stdout
    assert "regression: " in r.stderr


def test_an_unknown_constant_is_refused_with_the_names_it_knows():
    r = _regress("--planners", "rrt", "--no-network", "--set", "frictoin=0.4")
    assert r.returncode == 2
    assert "unknown 'frictoin'" in r.stderr and "friction" in r.stderr and "Traceback" not in r.stderr


def test_network_signatures_compare_at_the_tolerance():
    import torch

    from langrrt.evaluation import network_golden as ng

    t = torch.linspace(-1, 1, 300).reshape(3, 100)
    g = {"cnn": ng.signature(t)}
    assert ng.compare(g, {"cnn": ng.signature(t * (1 + ng.TOLERANCE / 10))}, "e", "modules") == []
    moved = ng.compare(g, {"cnn": ng.signature(t * (1 + ng.TOLERANCE * 10))}, "e", "modules")
    assert moved and all(m[0] == "e" and m[1].startswith("cnn[") for m in moved)
    assert ng.compare(g, {}, "e", "modules") == [("e", "cnn", pytest.approx(float("nan"), nan_ok=True),
                                                  pytest.approx(float("nan"), nan_ok=True))]
