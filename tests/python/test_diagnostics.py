"""The diagnostics on constructed cases, the view geometry they rest on, and `langrrt diagnose`."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import obj, room

import langrrt
from langrrt.models.diagnostics import cosine, referent_share, stop_auc
from langrrt.models.view import GRID, SCENE_PPM, SCENE_SIZE, cell_world


def test_a_perfect_predictor_agrees_and_ranks_perfectly():
    moves = np.random.default_rng(0).normal(size=(50, 2))
    assert np.allclose(cosine(moves, 3.0 * moves), 1.0)
    assert np.allclose(cosine(moves, -moves), -1.0)
    assert stop_auc([0.9, 0.8, 0.1, 0.2, 0.3], [1, 1, 0, 0, 0]) == 1.0
    assert stop_auc([0.1, 0.9], [1, 0]) == 0.0
    assert stop_auc([0.5, 0.5], [1, 0]) == 0.5  # a tie counts a half
    assert stop_auc([0.5, 0.5], [0, 0]) is None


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
    data = tmp_path / "d"
    r = subprocess.run([sys.executable, "-m", "langrrt", "demos", "--count", "4", "--seed", "21", "--out", str(data),
                        "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "langrrt", "diagnose", "--model", str(Path(__file__).resolve().parents[2] / "export" / "default-bow"), "--data", str(data),
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("direction_agreement", "direction_agreement_per_verb", "referent_attention", "referent_attention_root",
                "gripper_accuracy", "stop_auc", "n", "close_probability_at_closes", "close_probability_elsewhere"):
        assert key in d
    assert -1 <= d["direction_agreement"] <= 1 and d["n"] > 0 and d["demonstrations"] == 4
    bad = subprocess.run([sys.executable, "-m", "langrrt", "diagnose", "--model", str(tmp_path), "--data", str(data)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "no model.pt" in bad.stderr and bad.stderr.count("\n") == 1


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
