"""The ceiling (models.ceiling): a network whose words' maps are the referent masks; and the
driving diagnostics on constructed cases (a map all on the patient and a head that drives straight
to it reaches)."""

import numpy as np
import pytest
import torch
from conftest import demo_folder, obj, room

import langrrt
from langrrt.language import parse
from langrrt.models.basics import Plan
from langrrt.models.cache import SceneCache
from langrrt.models.ceiling import CeilingNet, clause_of
from langrrt.models.diagnostics import at_start
from langrrt.models.objects import radii_of
from langrrt.models.view import GRID, SCENE_PPM, SCENE_SIZE, cell_world


def _scene():  # the robot at (1, 2) facing +x; every object more than 1.5 m away
    return room(obj(0, "ball", 3.2, 2.6), obj(1, "block", 3.0, 1.0, color="blue"), obj(2, "house", 1.2, 3.5))


def test_a_plan_gives_back_its_clause():
    clause = parse("push the red ball towards the blue block").tree.clauses[0]
    assert str(clause_of(Plan.of(clause))) == str(clause)


def test_the_ceilings_maps_are_the_referents_spread_over_their_cells():
    world = langrrt.World(_scene())
    s0 = world.initial_state()
    net = CeilingNet().eval()
    clause = parse("approach the red ball").tree.clauses[0]  # post-order: ball, red, approach
    out = SceneCache(net, world).step([Plan.of(clause)], [s0], None)[0]
    maps = [a[0].numpy() for a in out.attention]
    cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
    poses, radii = np.asarray(s0.object_poses), radii_of(world.map_json()["objects"])

    def mass_near(m, objects):
        near = np.zeros(len(cells), bool)
        for i in objects:
            near |= np.hypot(cells[:, 0] - poses[i, 0], cells[:, 1] - poses[i, 1]) <= radii[i] + 0.2 + 0.3
        return float(m[near].sum())

    ball, red, root = maps
    assert mass_near(ball, [0]) == pytest.approx(1.0, abs=1e-5)  # the one ball
    assert mass_near(red, [0, 2]) == pytest.approx(1.0, abs=1e-5)  # both red objects, nothing else
    assert mass_near(red, [0]) > 0.2 and mass_near(red, [2]) > 0.2
    assert mass_near(root, [0]) == pytest.approx(1.0, abs=1e-5)  # the verb: its patient
    assert all(m.max() * (m > 1e-9).sum() == pytest.approx(1.0, rel=1e-4) for m in maps)  # even over its cells


def test_a_map_all_on_the_patient_and_a_head_that_drives_straight_there_reaches():
    torch.manual_seed(0)
    net = CeilingNet().eval()
    with torch.no_grad():  # the head's move: a full step straight towards the root map's centroid, no turn
        net.head.linear.weight.zero_()
        net.head.linear.bias.zero_()
        net.head.linear.bias[10] = 1.0
        net.head.linear.bias[3:6] = -3.0  # sharp
        net.head.linear.bias[6] = 5.0  # the gripper left as it is
    episodes = [{"map": _scene(), "tree": str(parse(text).tree)}
                for text in ("approach the ball", "touch the ball", "touch the blue block", "approach the house")]
    start = at_start(net, episodes)
    assert start["object_accuracy"]["clause_root"] == 1.0 and start["object_accuracy"]["patient_phrase"] == 1.0
    assert start["closed_loop_reach"]["all"] == 1.0
    on = start["closed_loop_reach_on_target"]
    assert on["all"] == 1.0 and on["episodes"] == 4 and on["elsewhere"]["episodes"] == 0
    for verb in ("approach", "touch"):
        trace = start["distance_trace"][verb]
        assert trace["start"] > 1.5 and trace["closest"] < 0.7 and trace["end"] == trace["closest"]


def test_map_tracking_scores_the_root_map_at_every_state_of_the_drive():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "map_tracking", Path(__file__).resolve().parents[2] / "benchmarks" / "map_tracking.py")
    tracking = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tracking)
    net = CeilingNet().eval()
    with torch.no_grad():  # a full step straight at the map's centroid: the ball, all the way
        net.head.linear.weight.zero_()
        net.head.linear.bias.zero_()
        net.head.linear.bias[10] = 1.0
        net.head.linear.bias[6] = 5.0
    reached, on, rollout = tracking.map_on_patient(net, {"map": _scene(), "tree": str(parse("approach the ball").tree)})
    assert reached and len(on) == len(rollout["states"]) > 5 and all(on)
    assert tracking.map_on_patient(net, {"map": _scene(), "tree": str(parse("grab the ball").tree)}) is None


def test_a_guarded_move_lets_a_full_step_head_touch_a_fixed_object():
    # A house is fixed: a full step into it is invalid, and an unguarded greedy rollout ends
    # there, a step short of contact; guarded, the rejected step is retried shorter.
    from langrrt.models.rollout import greedy_rollout

    net = CeilingNet().eval()
    with torch.no_grad():
        net.head.linear.weight.zero_()
        net.head.linear.bias.zero_()
        net.head.linear.bias[10] = 1.0
        net.head.linear.bias[6] = 5.0
    episode = {"map": _scene(), "tree": str(parse("touch the house").tree)}
    world = langrrt.World(episode["map"])
    plain = greedy_rollout(net, episode, world, oracle_stop=True)
    guarded = greedy_rollout(net, episode, world, oracle_stop=True, guarded=True)
    assert not plain["reached"] and len(plain["moves"]) < 30 and "needs contact" in plain["reason"]
    assert guarded["reached"] and guarded["success"]
    steps = [np.hypot(m[0], m[1]) for m in guarded["moves"]]
    assert min(steps) < 0.5 * max(steps)  # the last steps were shortened, not the plain ones repeated


def test_a_ceiling_model_trains_saves_loads_and_refuses_to_export(tmp_path):
    import subprocess
    import sys

    demos = demo_folder(tmp_path / "d", 4, 45)
    out = tmp_path / "m"
    r = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demos), "--out", str(out), "--ceiling",
                        "--epochs-frames", "1", "--epochs-recurrent", "1", "--epochs2", "1", "--batch", "2",
                        "--threads", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from langrrt.models.loading import load_model

    assert isinstance(load_model(out), CeilingNet)
    r = subprocess.run([sys.executable, "-m", "langrrt", "export", "--model", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "ceiling" in r.stderr
