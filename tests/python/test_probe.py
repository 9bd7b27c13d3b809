"""benchmarks/feature_probe.py: its scoring on constructed cases, and a short run end to end."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
spec = importlib.util.spec_from_file_location("feature_probe", BENCH / "feature_probe.py")
probe = importlib.util.module_from_spec(spec)
spec.loader.exec_module(probe)


def test_a_probe_peaked_on_each_unique_object_scores_one_and_elsewhere_zero():
    maps = probe.load_maps("test", 2, 6)
    objs, cells = maps.objects, maps.cells
    target, which = probe.targets(objs, cells)
    assert (target >= 0).any() and ((target >= 0) == (which >= 0)).all()
    logits = torch.full((len(objs), len(probe.ATTRS), len(cells[0])), -5.0)
    for i in range(len(objs)):
        for a in range(len(probe.ATTRS)):
            if target[i, a] >= 0:
                logits[i, a, target[i, a]] = 5.0
    right = probe.accuracy(logits, objs, cells, which)
    assert right["shape"]["accuracy"] == 1.0 and right["color"]["accuracy"] == 1.0
    assert 0 < right["shape"]["chance"] < 1
    # Each peak moved to another object's cell (where there is one): never right.
    wrong = logits.clone()
    for i, (xy, _) in enumerate(objs):
        for a in range(len(probe.ATTRS)):
            if which[i, a] >= 0 and len(xy) > 1:
                k = (which[i, a] + 1) % len(xy)
                cell = int(np.argmin(np.hypot(cells[i][:, 0] - xy[k, 0], cells[i][:, 1] - xy[k, 1])))
                wrong[i, a] = -5.0
                wrong[i, a, cell] = 5.0
    assert probe.accuracy(wrong, objs, cells, which)["shape"]["accuracy"] < 0.2


def test_a_short_probe_run_prints_its_figures_on_the_way_and_saves_its_cnn_as_a_backbone(tmp_path):
    r = subprocess.run([sys.executable, str(BENCH / "feature_probe.py"), "--cnn", "patch", "--train-cnn", "--minutes",
                        "0.03", "--report-at", "0.01", "--save-cnn", str(tmp_path / "b.pt"), "--train-maps", "30",
                        "--test-maps", "10"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert 0 <= out["shape"]["accuracy"] <= 1 and out["steps"] >= 1 and out["cnn_trained"] is True
    assert len(out["reports"]) == 1 and out["reports"][0]["steps"] <= out["steps"]
    from langrrt.models.pretrain import load_backbone

    saved = load_backbone(str(tmp_path / "b.pt"), "patch")
    assert saved["info"]["probe"]["steps"] == out["steps"] and "patch.weight" in saved["state"]


def test_dense_labels_mark_each_objects_cell_with_its_shape_and_colour_and_nothing_elsewhere():
    maps = probe.load_maps("test", 2, 4)
    objs, cells, labels = maps.objects, maps.cells, maps.labels  # (shape, colour, size) per cell
    none_shape, none_colour = len(probe.SHAPES), len(probe.COLORS)
    for i, ((xy, specs), cw) in enumerate(zip(objs, cells)):
        marked = np.flatnonzero(labels[i, 0] != none_shape)
        assert (labels[i, 1, marked] != none_colour).all() and len(marked) <= len(specs)
        for k, o in enumerate(specs):
            c = int(np.argmin(np.hypot(cw[:, 0] - xy[k, 0], cw[:, 1] - xy[k, 1])))
            assert c in marked
        assert (labels[i, 0] == none_shape).sum() == len(cw) - len(marked)
    # A dense probe whose logits say exactly those labels localises every unique attribute.
    target, which = probe.targets(objs, cells)
    head = probe.LabelHead(4)
    scores = torch.full((len(objs), len(probe.ATTRS), len(cells[0])), -30.0)
    for i in range(len(objs)):
        for c in np.flatnonzero(labels[i, 0] != none_shape):
            scores[i, labels[i, 0, c], c] = 0.0
            scores[i, len(probe.SHAPES) + labels[i, 1, c], c] = 0.0
    assert probe.accuracy(scores, objs, cells, which)["shape"]["accuracy"] == 1.0
    f = torch.randn(2, 4, 32, 32)
    assert probe.head_logits(head, f).shape == (2, len(probe.ATTRS), 1024)
    assert head.loss(f, torch.from_numpy(labels[:2])).item() > 0


def test_crop_localisation_asks_the_map_probes_question_of_the_crops():
    maps = probe.load_maps("test", 2, 6)
    objs, cells = maps.objects, maps.cells
    shapes = [probe.SHAPES.index(o["shape"]) for _, specs in objs for o in specs]
    exact = torch.full((len(shapes), len(probe.SHAPES)), -9.0)
    exact[torch.arange(len(shapes)), torch.tensor(shapes)] = 0.0  # every crop classified right
    right = probe.crop_localisation(exact, objs, cells)
    assert right["accuracy"] == 1.0 and right["n"] > 0 and 0 < right["chance"] < 1
    flat = torch.zeros(len(shapes), len(probe.SHAPES))  # no preference: the first object always
    assert probe.crop_localisation(flat, objs, cells)["accuracy"] < 0.6
