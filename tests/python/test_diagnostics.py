"""The diagnostics on constructed cases, the view geometry they rest on, and `langrrt diagnose`."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import obj, room

import langrrt
from langrrt.models.diagnostics import _rows, cosine, referent_share, stop_auc, summarise
from langrrt.models.objects import ObjectScores, radii_of, score_map, visible, word_referents
from langrrt.models.view import GRID, SCENE_PPM, SCENE_SIZE, cell_world


def test_a_perfect_predictor_agrees_and_ranks_perfectly():
    moves = np.random.default_rng(0).normal(size=(50, 2))
    assert np.allclose(cosine(moves, 3.0 * moves), 1.0)
    assert np.allclose(cosine(moves, -moves), -1.0)
    assert stop_auc([0.9, 0.8, 0.1, 0.2, 0.3], [1, 1, 0, 0, 0]) == 1.0
    assert stop_auc([0.1, 0.9], [1, 0]) == 0.0
    assert stop_auc([0.5, 0.5], [1, 0]) == 0.5  # a tie counts a half
    assert stop_auc([0.5, 0.5], [0, 0]) is None


def _scene(world):
    return cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM))


def test_a_map_all_on_the_referent_has_object_accuracy_one_and_share_one():
    m = room(obj(0, "ball", 3.0, 1.0, color="red"), obj(1, "block", 1.5, 3.0, color="red"),
             obj(2, "ball", 2.5, 3.2, color="blue"))
    world = langrrt.World(m)
    cells, specs = _scene(world), m["objects"]
    poses, radii = np.asarray(world.initial_state().object_poses), radii_of(specs)
    on = np.hypot(cells[:, 0] - 3.0, cells[:, 1] - 1.0) <= 0.3
    probs = on / on.sum()
    assert score_map(probs, cells, poses, radii, [0, 1, 2], {0}) == (True, 1.0, pytest.approx(1 / 3))
    acc, share, _ = score_map(probs, cells, poses, radii, [0, 1, 2], {2})  # the same map, another referent
    assert not acc and share == 0.0
    assert score_map(probs, cells, poses, radii, [1, 2], {0}) is None  # no referent in view: not scored
    # A uniform map's share is about the referent's share of the area near any object.
    acc, share, _ = score_map(np.full(len(cells), 1 / len(cells)), cells, poses, radii, [0, 1, 2], {0})
    assert 0.1 < share < 0.6


def test_words_refer_to_what_the_oracle_and_their_attribute_say():
    m = room(obj(0, "ball", 3.0, 1.0, color="red"), obj(1, "block", 1.5, 3.0, color="red"),
             obj(2, "ball", 2.5, 3.2, color="blue"), obj(3, "cup", 3.4, 3.4, color="red", size="big"))
    world = langrrt.World(m)
    clause = langrrt.language.parse_sexpr("(push (red ball) (towards (left_of block cup)))").clauses[0]
    refs = word_referents(world, clause, m["objects"])
    # post-order: ball, red, block, cup, left_of, towards, push
    assert refs[0] == {"noun": {0, 2}}
    assert refs[1] == {"patient_phrase": {0}, "colour": {0, 1, 3}}
    assert refs[4] == {"relation": {1}, "word:left_of": {1}} and refs[6] == {"clause_root": {0}}
    assert refs[5] == {"word:towards": {1}}  # a preposition: its landmark
    scores = ObjectScores()
    cells = _scene(world)
    maps = [np.where(np.hypot(cells[:, 0] - 3.0, cells[:, 1] - 1.0) <= 0.3, 1.0, 0.0) for _ in refs]
    scores.add(refs, maps, cells, np.asarray(world.initial_state().object_poses), radii_of(m["objects"]),
               visible(m["objects"]))
    s = scores.summary()
    assert s["object_accuracy"]["patient_phrase"] == 1.0 and s["object_share"]["clause_root"] == 1.0
    assert s["object_accuracy"]["relation"] == 0.0 and s["object_chance"]["colour"] == 0.75
    assert s["object_frames"]["noun"] == 3  # ball, block, cup
    # each relation and preposition alone, beside its chance (the maps are all on the red ball)
    assert s["relation_words"] == {"left_of": {"accuracy": 0.0, "share": 0.0, "chance": 0.25, "n": 1},
                                   "towards": {"accuracy": 0.0, "share": 0.0, "chance": 0.25, "n": 1}}
    assert "word:left_of" not in s["object_accuracy"]


def test_a_constant_forward_predictor_agrees_as_much_as_the_baseline():
    rows = _rows()
    rng = np.random.default_rng(1)
    for move in rng.normal(size=(40, 2)) + [0.8, 0.0]:
        rows["pred"].append(np.array([0.7, 0.0]))
        rows["move"].append(move)
        rows["verb"].append("approach")
    rows["stop_score"], rows["stop_label"] = [0.9, 0.1], [True, False]
    out = summarise(rows)
    assert out["direction_agreement"] == out["direction_agreement_baseline"]
    assert 0 < out["direction_agreement_baseline"] < 1
    assert out["grip_close_precision"] is None and out["grip_close_recall"] is None  # no gripper states
    rows["close_pred"], rows["close_grasps"] = [True, True, True, False], [True, False, False, True]
    out = summarise(rows)
    assert out["grip_close_precision"] == pytest.approx(1 / 3, abs=1e-4) and out["grip_close_recall"] == 0.5


def test_closing_grasps_where_the_world_says_and_the_rollout_reaches_with_the_oracle_as_stop():
    """The ground truth of grip_close_*: the world's own grasp. And closed-loop reach on a scene the
    robot completes by standing still: the start state already is reached after no move."""
    from langrrt.models.network import SceneNet
    from langrrt.models.rollout import greedy_rollout

    w = langrrt.World(room(obj(0, "triangle", 1.11, 2.0)))
    assert w.extend(w.initial_state(), (0, 0, 0, "close")).holding_index == 0
    far = langrrt.World(room(obj(0, "triangle", 3.0, 3.0)))
    assert far.extend(far.initial_state(), (0, 0, 0, "close")).holding_index is None
    ep = {"map": room(obj(0, "ball", 3.2, 3.2)), "tree": "(leave ball)"}
    world = langrrt.World(ep["map"])
    r = greedy_rollout(SceneNet().eval(), ep, world, max_steps=5, oracle_stop=True)
    judged = langrrt.Oracle(world, ep["tree"]).judge(r["states"])["satisfied"]
    assert r["reached"] == judged and len(r["moves"]) <= 5
    assert len(r["stop_at_reach"]) == (1 if r["reached"] else 0)


def test_a_map_all_on_the_patient_has_referent_attention_one():
    cells = cell_world((2.0, 2.0))
    patient = (2.6, 2.5)
    near = np.hypot(cells[:, 0] - patient[0], cells[:, 1] - patient[1]) <= 0.3 + 0.1
    on = np.where(near, 1.0, 0.0)
    share, chance = referent_share(on, cells, patient, 0.1)
    assert share == 1.0 and 0 < chance < 0.02
    uniform, chance2 = referent_share(np.ones(len(cells)), cells, patient, 0.1)
    assert uniform == pytest.approx(chance) and chance2 == chance
    assert referent_share(1.0 - on, cells, patient, 0.1)[0] == 0.0


@pytest.mark.parametrize("bx, by", [(2.0, 2.0), (3.3, 1.2), (0.7, 3.6)])
def test_grid_cells_are_where_the_scene_view_draws_things(bx, by):
    """The cell nearest an object is the cell of the scene view in which it is drawn."""
    m = room(obj(0, "ball", bx, by, color="red"))
    world = langrrt.World(m)
    s = world.initial_state()
    img = world.observe_scene(s, SCENE_SIZE, SCENE_PPM).astype(int)
    red = np.all(np.abs(img - np.array(langrrt._core.color_table()["red"])) < 25, axis=2)
    rows, cols = np.nonzero(red)
    cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM))
    r, c = divmod(int(np.argmin(np.hypot(cells[:, 0] - bx, cells[:, 1] - by))), GRID)
    px = SCENE_SIZE / GRID
    assert abs(rows.mean() / px - (r + 0.5)) < 1.0 and abs(cols.mean() / px - (c + 0.5)) < 1.0


def test_langrrt_diagnose_prints_every_figure(tmp_path):
    data, eps = tmp_path / "d", tmp_path / "e"
    r = subprocess.run([sys.executable, "-m", "langrrt", "demos", "--count", "4", "--seed", "21", "--out", str(data),
                        "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "langrrt", "maps", "--split", "test-2", "--count", "3", "--seed", "21",
                        "--out", str(eps), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    model = str(Path(__file__).resolve().parents[2] / "export" / "default-bow")
    r = subprocess.run([sys.executable, "-m", "langrrt", "diagnose", "--model", model, "--data", str(data),
                        "--episodes", str(eps), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("direction_agreement", "direction_agreement_per_verb", "referent_attention", "referent_attention_root",
                "gripper_accuracy", "stop_auc", "n", "close_probability_at_closes", "close_probability_elsewhere",
                "direction_agreement_baseline", "object_accuracy", "object_share", "object_chance",
                "grip_close_precision", "grip_close_recall", "start"):
        assert key in d, key
    assert -1 <= d["direction_agreement"] <= 1 and d["n"] > 0 and d["demonstrations"] == 4
    assert 0 <= d["object_accuracy"]["patient_phrase"] <= 1 and 0 < d["object_chance"]["patient_phrase"] < 1
    start = d["start"]
    assert start["episodes"] == 3 and set(start["object_accuracy"]) >= {"patient_phrase", "clause_root"}
    assert sum(start["closed_loop_reach"]["episodes_per_verb"].values()) == 3
    assert 0 <= start["closed_loop_reach"]["all"] <= 1 and "n" in start["stop_at_reach"]
    on = start["closed_loop_reach_on_target"]
    assert on["episodes"] + on["elsewhere"]["episodes"] == 3  # every episode's patient is in view at its start
    reached = sum(r * n for r, n in zip(start["closed_loop_reach"]["per_verb"].values(),
                                        start["closed_loop_reach"]["episodes_per_verb"].values()))
    split = sum((part["all"] or 0) * part["episodes"] for part in (on, on["elsewhere"]))
    assert abs(reached - split) < 1e-3  # the two parts add up to the whole
    for trace in start["distance_trace"].values():
        assert trace["closest"] <= min(trace["start"], trace["end"])  # closest of each episode: so of the medians
    text = subprocess.run([sys.executable, "-m", "langrrt", "diagnose", "--model", model, "--episodes", str(eps)],
                          capture_output=True, text=True)
    assert text.returncode == 0 and "closed-loop reach" in text.stdout and "patient_phrase" in text.stdout
    assert "on the patient at the start" in text.stdout and "distance to the patient" in text.stdout
    for args, msg in ((["--model", str(tmp_path), "--data", str(data)], "no model.pt"),
                      (["--model", model], "give --data"),
                      (["--model", model, "--episodes", str(data / "nothing")], "not a folder of episode files")):
        bad = subprocess.run([sys.executable, "-m", "langrrt", "diagnose", *args], capture_output=True, text=True)
        assert bad.returncode == 2 and msg in bad.stderr and bad.stderr.count("\n") == 1, bad.stderr


def test_the_tree_stop_auc_ranks_completing_nodes_over_the_rest_ties_half():
    from langrrt.evaluation.tables import tree_stop_auc

    # The root (first) is left out of the ranking.
    assert tree_stop_auc([0.99, 0.1, 0.2, 0.9, 0.8], [True, False, False, True, True]) == 1.0
    assert tree_stop_auc([0.0, 0.9, 0.1], [False, False, True]) == 0.0
    assert tree_stop_auc([0.0, 0.5, 0.5], [False, True, False]) == 0.5
    assert tree_stop_auc([0.0, 0.3, 0.6, 0.3], [False, True, False, False]) == 0.25
    assert tree_stop_auc([0.0, 0.3], [False, True]) is None  # one class only


def test_wilson_intervals_match_known_values():
    from langrrt.evaluation.tables import wilson

    for (k, n), (lo, hi) in {(5, 10): (0.2366, 0.7634), (0, 10): (0.0, 0.2775), (10, 10): (0.7225, 1.0),
                             (81, 263): (0.2553, 0.3662)}.items():
        got = wilson(k, n)
        assert abs(got[0] - lo) < 1e-3 and abs(got[1] - hi) < 1e-3, (k, n, got)


def test_a_distance_trace_is_the_start_the_closest_and_the_end_distance_to_the_nearest_patient():
    from types import SimpleNamespace

    from langrrt.models.diagnostics import distance_trace

    objects = [(3.0, 0.0, 0.0), (0.0, 4.0, 0.0)]
    states = [SimpleNamespace(robot_pose=(x, 0.0, 0.0), object_poses=objects) for x in (0.0, 2.0, 2.5, 1.0)]
    assert distance_trace(states, {0}) == (3.0, 0.5, 2.0)
    assert distance_trace(states, {0, 1}) == (3.0, 0.5, 2.0)  # the nearest of the patient's objects
    assert distance_trace(states[:1], {1}) == (4.0, 4.0, 4.0)
