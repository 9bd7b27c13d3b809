"""The vision backbone pretrained on the world's own labels (models.pretrain) and its use in
training: frozen, at a lower rate, or pretrained inside the run."""

import subprocess
import sys

import numpy as np
import pytest
import torch
from conftest import demo_folder, obj, room

from langrrt import _core
from langrrt.models.cnn import SceneCNN
from langrrt.models.pretrain import (LABELLED, LabelHead, cell_labels, load_backbone, load_labelled_maps,
                                     pretrain_backbone, save_backbone)
from langrrt.models.train import SceneTrainConfig, train_scene
from langrrt.models.view import GRID, SCENE_PPM, SCENE_SIZE, cell_world
from langrrt.shapes import COLORS, SHAPES, SIZES


def test_each_object_is_labelled_at_its_nearest_cell_and_every_other_cell_holds_nothing():
    m = room(obj(0, "ball", 1.8, 2.0, color="blue"), obj(1, "house", 3.0, 3.3, size="big", color="green"))
    world = _core.World(m)
    s = world.initial_state()
    cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
    xy = np.asarray(s.object_poses)[:, :2]
    labels = cell_labels([(xy, m["objects"])], [cells])[0]
    assert labels.shape == (len(LABELLED), GRID * GRID)
    for k, o in enumerate(m["objects"]):
        c = int(np.argmin(np.hypot(cells[:, 0] - xy[k, 0], cells[:, 1] - xy[k, 1])))
        assert labels[:, c].tolist() == [SHAPES.index(o["shape"]), COLORS.index(o["color"]), SIZES.index(o["size"])]
    nothing = (labels[0] == len(SHAPES)).sum()
    assert nothing == GRID * GRID - 2 and (labels[1] == len(COLORS)).sum() == nothing


def test_pretraining_lowers_the_label_loss_on_the_maps_it_trains_on():
    torch.manual_seed(0)
    maps = load_labelled_maps("train", 1, 6)
    cnn = SceneCNN()
    head = LabelHead(32)
    labels = torch.from_numpy(maps.labels)
    with torch.no_grad():
        before = float(head.loss(cnn(torch.from_numpy(maps.views)), labels))
    head, steps = pretrain_backbone(cnn, maps, minutes=5, head=head, batch=6, max_steps=40)
    with torch.no_grad():
        after = float(head.loss(cnn(torch.from_numpy(maps.views)), labels))
    assert steps == 40 and after < 0.5 * before


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return demo_folder(tmp_path_factory.mktemp("demos"), 6, 41)


def _config(**kw):
    return SceneTrainConfig(epochs_frames=1, epochs_recurrent=0, epochs_stop=1, batch=3, threads=1, **kw)


def test_a_frozen_backbone_is_the_trained_models_cnn_to_the_bit_and_a_scaled_one_learns(demos, tmp_path):
    torch.manual_seed(5)
    backbone = SceneCNN()
    save_backbone(backbone, str(tmp_path / "b.pt"), {"cnn": "patch", "note": "a test"})
    frozen = tmp_path / "frozen"
    rec = train_scene(demos, frozen, _config(backbone=str(tmp_path / "b.pt"), backbone_lr_scale=0.0), progress=False)
    assert rec["backbone"]["lr_scale"] == 0.0 and rec["backbone"]["note"] == "a test"
    state = torch.load(frozen / "model.pt", weights_only=True)["model"]
    for name, t in backbone.state_dict().items():
        assert torch.equal(state[f"cnn.{name}"], t), name
    moved = tmp_path / "moved"
    train_scene(demos, moved, _config(backbone=str(tmp_path / "b.pt"), backbone_lr_scale=0.1), progress=False)
    state = torch.load(moved / "model.pt", weights_only=True)["model"]
    assert not torch.equal(state["cnn.patch.weight"], backbone.state_dict()["patch.weight"])


def test_pretraining_in_the_run_writes_the_backbone_and_a_rerun_reads_it(demos, tmp_path):
    out = tmp_path / "m"
    cfg = _config(pretrain_minutes=0.02, pretrain_maps=4, backbone_lr_scale=0.0)
    rec = train_scene(demos, out, cfg, progress=False)
    info = rec["backbone"]
    assert info["file"] == str(out / "backbone.pt") and info["steps"] >= 1
    assert set(info["probe"]) == {"shape", "color"} and 0 <= info["probe"]["shape"]["accuracy"] <= 1
    data = load_backbone(str(out / "backbone.pt"), "patch")
    again = train_scene(demos, out, cfg, progress=False)  # not resumed: the backbone file is read, not retrained
    assert again["backbone"]["steps"] == info["steps"]
    state = torch.load(out / "model.pt", weights_only=True)["model"]
    assert torch.equal(state["cnn.mix.weight"], data["state"]["mix.weight"])


def test_bad_backbones_are_named_with_status_2(demos, tmp_path):
    def train(*flags):
        return subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demos), "--out",
                               str(tmp_path / "o"), *flags], capture_output=True, text=True)

    r = train("--backbone", str(tmp_path / "none.pt"))
    assert r.returncode == 2 and "--backbone" in r.stderr and "not a file" in r.stderr
    (tmp_path / "junk.pt").write_bytes(b"junk")
    r = train("--backbone", str(tmp_path / "junk.pt"))
    assert r.returncode == 2 and "cannot read it" in r.stderr
    torch.save({"something": 1}, tmp_path / "other.pt")
    r = train("--backbone", str(tmp_path / "other.pt"))
    assert r.returncode == 2 and "not a backbone file" in r.stderr
    save_backbone(SceneCNN(), str(tmp_path / "patch.pt"), {"cnn": "patch"})
    r = train("--backbone", str(tmp_path / "patch.pt"), "--cnn", "sparse")
    assert r.returncode == 2 and "holds a 'patch' CNN" in r.stderr
    r = train("--backbone", str(tmp_path / "patch.pt"), "--pretrain-minutes", "1")
    assert r.returncode == 2 and "give one" in r.stderr
    assert not (tmp_path / "o").exists() and len(r.stderr.strip().splitlines()) == 1


def test_a_frozen_sparse_backbone_keeps_each_demonstrations_windows_and_gives_the_cnns_features(demos):
    from langrrt.models.data import load_scene_demos, render_scenes
    from langrrt.models.frames import demo_features
    from langrrt.models.network import SceneNet

    torch.manual_seed(2)
    net = SceneNet(cnn="sparse")
    ds = load_scene_demos(demos, None, False)[:3]
    for p in net.cnn.parameters():
        p.requires_grad_(False)
    first = demo_features(net, ds, "fp32")[0]
    assert len(net._frozen_window_cache) == 3
    again = demo_features(net, ds[::-1], "fp32")[0]  # from the kept windows, in another order
    with torch.no_grad():
        full = net.cnn(render_scenes([(d.world, s) for d in ds for s in d.scene_states]))
    assert float((first - full).abs().max()) <= 1e-5 * float(full.abs().max())
    n0 = len(ds[2].scene_states)
    assert torch.allclose(again[:n0], first[-n0:], atol=1e-6)


def test_a_labelled_backbones_features_are_its_label_heads_answer_laid_out_as_exact_features(demos, tmp_path):
    # (issue 43) --cnn sparse-labels: the backbone's label head as the features, in the features
    # ceiling's channels; its file must hold the head, and it is not exported (no C++ label head).
    from langrrt.models.cnn import SparseDetectorCNN
    from langrrt.models.features_ceiling import EXACT_CHANNELS
    from langrrt.models.frames import render_scenes

    torch.manual_seed(9)
    cnn, head = SparseDetectorCNN(), LabelHead(32)
    save_backbone(cnn, str(tmp_path / "b.pt"), {"cnn": "sparse"}, head)
    save_backbone(cnn, str(tmp_path / "headless.pt"), {"cnn": "sparse"})
    out = tmp_path / "m"
    train_scene(demos, out, _config(cnn="sparse-labels", backbone=str(tmp_path / "b.pt"), backbone_lr_scale=0.0),
                progress=False)
    from langrrt.models.loading import load_model

    net = load_model(out)
    world = _core.World(room(obj(0, "ball", 3.2, 2.6, color="blue"), obj(1, "block", 3.0, 1.0)))
    image = render_scenes([(world, world.initial_state())])
    with torch.no_grad():
        f, raw = net.cnn(image)[0], cnn(image)
        for a, (field, values) in enumerate(LABELLED):
            p = torch.softmax(head.heads[a](raw), 1)[0]
            first = EXACT_CHANNELS.index(f"{field}:{values[0]}")
            assert torch.allclose(f[first:first + len(values)], p[:-1], atol=1e-5), field
            if a == 0:
                assert torch.allclose(f[0], 1 - p[-1], atol=1e-5)  # occupied
    assert not f[len(EXACT_CHANNELS):].any()

    def run(*args):
        return subprocess.run([sys.executable, "-m", "langrrt", *args], capture_output=True, text=True)

    r = run("export", "--model", str(out))
    assert r.returncode == 2 and "not one the C++ guide runs yet" in r.stderr
    r = run("train", "--data", str(demos), "--out", str(tmp_path / "o"), "--cnn", "sparse-labels")
    assert r.returncode == 2 and "give --backbone FILE" in r.stderr
    r = run("train", "--data", str(demos), "--out", str(tmp_path / "o"), "--cnn", "sparse-labels",
            "--backbone", str(tmp_path / "headless.pt"))
    assert r.returncode == 2 and "holds none" in r.stderr and not (tmp_path / "o").exists()
