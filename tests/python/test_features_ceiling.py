"""The features ceiling (models.features_ceiling): scene features that are each cell's exact
attributes; and the features' normalisation (models.cnn.normalised) that makes their scale moot."""

import subprocess
import sys

import numpy as np
import pytest
import torch
from conftest import demo_folder, obj, room

import langrrt
from langrrt.models.cnn import FEATURE_NORM_EPS, normalised
from langrrt.models.features_ceiling import EXACT_CHANNELS, ExactFeatures, FeaturesCeilingNet
from langrrt.models.view import GRID, SCENE_PPM, SCENE_SIZE, cell_world

CH = {name: k for k, name in enumerate(EXACT_CHANNELS)}


def _scene():
    return room(obj(0, "ball", 3.2, 2.6, color="blue", size="big"), obj(1, "block", 3.0, 1.0, color="green"),
                obj(2, "cup", 1.2, 3.3, size="big", color="yellow", lid="on"), obj(3, "ball", 1.2, 3.3, inside=2))


def _cells(world):
    return cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)


def test_each_visible_objects_attributes_lie_on_its_cells_and_the_floor_is_empty():
    world = langrrt.World(_scene())
    s0 = world.initial_state()
    f = ExactFeatures(world)(s0).view(-1, GRID * GRID).numpy()
    cells = _cells(world)
    assert f.shape[0] >= len(EXACT_CHANNELS) and not f[len(EXACT_CHANNELS):].any()  # the rest zero
    for (x, y), wanted in (((3.2, 2.6), ("shape:ball", "color:blue", "size:big")),
                           ((3.0, 1.0), ("shape:block", "color:green", "size:small")),
                           ((1.2, 3.3), ("shape:cup", "color:yellow", "size:big"))):
        k = int(np.argmin(np.hypot(cells[:, 0] - x, cells[:, 1] - y)))
        on = {EXACT_CHANNELS[c] for c in np.flatnonzero(f[:, k])}
        assert on == {"occupied", *wanted}, (x, y, on)
    # The ball inside the lidded cup is not drawn, so nothing says "red" or "small ball".
    assert not f[CH["color:red"]].any()
    assert f[CH["shape:ball"]].sum() == f[CH["color:blue"]].sum()
    # Far from every object (more than its radius, 0.2 m and a cell's half-diagonal): nothing.
    far = np.ones(len(cells), bool)
    for x, y in ((3.2, 2.6), (3.0, 1.0), (1.2, 3.3)):
        far &= np.hypot(cells[:, 0] - x, cells[:, 1] - y) > 0.8
    assert far.sum() > 500 and not f[:, far].any()


def test_the_features_follow_the_state_and_scale_multiplies_them():
    world = langrrt.World(_scene())
    s0 = world.initial_state()
    moved = world.extend(s0, (0.1, 0.0, 0.0))  # the robot alone moves: the features stay
    assert moved is not None
    exact = ExactFeatures(world)
    assert torch.equal(exact(s0), exact(moved))
    assert torch.equal(ExactFeatures(world, scale=30.0)(s0), 30.0 * exact(s0))


def test_a_layer_norm_makes_the_features_scale_moot():
    world = langrrt.World(_scene())
    s0 = world.initial_state()
    one = FeaturesCeilingNet(feature_norm="layer").features_of([(world, s0)])
    thirty = FeaturesCeilingNet(feature_norm="layer", feature_scale=30.0).features_of([(world, s0)])
    assert torch.allclose(one, thirty, rtol=0.01, atol=1e-3)
    occupied = one[0, CH["occupied"]] > 0
    assert occupied.any() and (one[0, :, ~occupied] == 0).all()  # empty floor: all channels equal, stays 0
    cell = one[0, :, occupied][:, 0]
    assert float(cell.mean()) == pytest.approx(0.0, abs=1e-5)
    assert float(cell.var(unbiased=False)) == pytest.approx(1.0, rel=0.01)
    x = torch.randn(2, 32, 4, 4) * 7 + 3
    y = normalised(x, "layer")
    assert torch.allclose(y.mean(1), torch.zeros(2, 4, 4), atol=1e-5)
    assert torch.allclose(y.var(1, unbiased=False) * (1 + FEATURE_NORM_EPS / x.var(1, unbiased=False)),
                          torch.ones(2, 4, 4), rtol=1e-4)
    assert torch.equal(normalised(x, "none"), x)


def test_a_features_ceiling_model_trains_loads_and_refuses_to_export(tmp_path):
    demos = demo_folder(tmp_path / "d", 4, 46)
    out = tmp_path / "m"
    r = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demos), "--out", str(out),
                        "--features-ceiling", "--feature-norm", "layer", "--word-scene", "leaves",
                        "--epochs-frames", "1", "--epochs-recurrent", "1", "--epochs2", "1", "--batch", "2",
                        "--threads", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from langrrt.models.loading import load_model

    net = load_model(out)
    assert isinstance(net, FeaturesCeilingNet) and net.feature_norm == "layer"
    r = subprocess.run([sys.executable, "-m", "langrrt", "export", "--model", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "features-ceiling model" in r.stderr


@pytest.mark.parametrize("flags, message", [
    (["--ceiling", "--features-ceiling"], "--ceiling and --features-ceiling: give one"),
    (["--feature-scale", "30"], "--feature-scale scales the exact features: give it with --features-ceiling"),
    (["--features-ceiling", "--feature-scale", "0"], "--feature-scale: 0.0 is not a positive number"),
    (["--feature-norm", "batch"], "invalid choice: 'batch'"),
])
def test_bad_features_ceiling_flags_are_refused_by_name(tmp_path, flags, message):
    r = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(tmp_path), "--out", str(tmp_path / "m"),
                        *flags], capture_output=True, text=True)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert not (tmp_path / "m").exists()


def test_colour_words_learn_on_a_hand_set_colour_detector(tmp_path):
    # The frozen-backbone failure (issue 43): words that never learnt to read fixed features. On a
    # fixed CNN whose features hold each cell's colours and nothing else (--cnn colours), the
    # colour words must learn from command-path pairs alone in a few hundred steps.
    from langrrt.models.data import load_scene_demos
    from langrrt.models.diagnostics import collect_scene, summarise
    from langrrt.models.loading import load_model
    from langrrt.models.network import SceneNet
    from langrrt.models.train import SceneTrainConfig, train_scene

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        demos = load_scene_demos(demo_folder(tmp_path / "d", 150, 77))
        val = load_scene_demos(demo_folder(tmp_path / "v", 40, 78))
        cfg = SceneTrainConfig(cnn="colours", word_scene="leaves", epochs_frames=4, epochs_recurrent=0, epochs_stop=1,
                               batch=8, lr=0.01, threads=1)
        train_scene(tmp_path / "d", tmp_path / "m", cfg, progress=False, demos=demos)
        trained = summarise(collect_scene(load_model(tmp_path / "m"), val))
        torch.manual_seed(0)
        untrained = summarise(collect_scene(SceneNet(cnn="colours", word_scene="leaves").eval(), val))
    finally:
        torch.set_num_threads(threads)
    chance = trained["object_chance"]["colour"]
    assert trained["object_frames"]["colour"] >= 50
    assert trained["object_accuracy"]["colour"] > chance + 0.15, (trained["object_accuracy"], chance)
    # and each colour's map holds its objects at twice the share of the cells near them (untrained: 1x)
    assert untrained["leaf_attention"]["color"]["ratio"] < 1.2 < 1.8 < trained["leaf_attention"]["color"]["ratio"]
    assert not any(p.requires_grad for p in load_model(tmp_path / "m").cnn.parameters())  # nothing of it learnt
