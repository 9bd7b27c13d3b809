"""Localisation probes on a scene CNN's features (issue: grounding): can the features say where
the one object of a shape, or of a colour, is? A diagnostic only, with object positions as
labels; it chooses a CNN in minutes instead of by whole trainings.

For each shape (7) and each colour (8), a 1x1 head maps the features to a softmax over the grid's
cells, trained by cross-entropy on the cell of the one object with that attribute (maps where
one object alone has it). On held-out maps a probe is right when its argmax cell lies nearest
that object. Beside the figures: chance, one in the map's visible objects.

    python benchmarks/feature_probe.py --model export/default            # the shipped CNN, frozen
    python benchmarks/feature_probe.py --cnn patch --train-cnn --minutes 4   # an architecture, trained on the labels
    python benchmarks/feature_probe.py --crops --minutes 2.5                 # object-centred crop classifier (shape)
    python benchmarks/feature_probe.py --cnn overlap --train-cnn --dense-labels --minutes 20   # every object's cell labelled

Maps: `--train-maps` of the train split (seed 1) and `--test-maps` of the test split (seed 2),
the scene view of each map's initial state. One torch thread unless `--threads`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import torch
from torch import nn

from langrrt.models.cnn import CNNS
from langrrt.models.pretrain import (ATTRS, LabelHead, LabelledMaps, accuracy, feature_channels, head_logits,
                                     load_labelled_maps, save_backbone, targets)
from langrrt.shapes import COLORS, SHAPES
from langrrt.models.view import SCENE_PPM, SCENE_SIZE

def load_maps(split: str, seed: int, count: int) -> LabelledMaps:
    """The first `count` maps of (split, seed): scene views of their initial states, the visible
    objects, the cells' world centres and the dense labels (langrrt.models.pretrain's)."""
    return load_labelled_maps(split, seed, count)


class Probe(nn.Module):
    """A 1x1 convolution per attribute: features (B, C, G, G) -> logits over the cells (B, A, G*G)."""

    def __init__(self, channels: int):
        super().__init__()
        self.head = nn.Conv2d(channels, len(ATTRS), 1)

    def forward(self, f):
        return self.head(f).flatten(2)


def run_probe(cnn: nn.Module, train_cnn: bool, minutes: float, train: LabelledMaps, test: LabelledMaps,
              batch: int = 32, lr: float = 3e-3, dense: bool = False, report_at: list[float] | None = None,
              on_report=None) -> dict:
    """Train the probe (and the CNN, if `train_cnn`) for `minutes`; the held-out accuracy at the end
    and (`report_at`) at those minutes on the way, each with its steps; `on_report(report)` after each."""
    cell, _ = targets(train.objects, train.cells)
    _, twhich = targets(test.objects, test.cells)
    channels = feature_channels(cnn)
    probe = LabelHead(channels) if dense else Probe(channels)
    labels = torch.from_numpy(train.labels)
    params = list(probe.parameters()) + (list(cnn.parameters()) if train_cnn else [])
    opt = torch.optim.Adam(params, lr=lr)
    cached = None
    if not train_cnn:  # frozen: the features once
        with torch.no_grad():
            cached = torch.cat([cnn(torch.from_numpy(train.views[k:k + 64])) for k in range(0, len(train.views), 64)])
    y = torch.from_numpy(cell)
    rng = np.random.default_rng(0)

    def evaluate(steps: int, seconds: float) -> dict:
        with torch.no_grad():
            feats = [cnn(torch.from_numpy(test.views[k:k + 64])) for k in range(0, len(test.views), 64)]
            if dense:
                logits = torch.cat([head_logits(probe, f) for f in feats])
            else:
                logits = torch.cat([probe(f) for f in feats])
        return {**accuracy(logits, test.objects, test.cells, twhich), "steps": steps, "minutes": round(seconds / 60, 2)}

    reports, pending = [], sorted(report_at or [])
    t0, steps, trained = time.perf_counter(), 0, 0.0
    while trained < 60 * minutes:
        t_step = time.perf_counter()
        idx = rng.choice(len(train.views), min(batch, len(train.views)), replace=False)
        f = cached[idx] if cached is not None else cnn(torch.from_numpy(train.views[idx]))
        if dense:
            loss = probe.loss(f, labels[idx])
        else:
            logits = probe(f)  # (B, A, G*G)
            t = y[idx]
            mask = t >= 0
            loss = nn.functional.cross_entropy(logits[mask], t[mask])
        opt.zero_grad()
        loss.backward()
        opt.step()
        steps += 1
        trained += time.perf_counter() - t_step  # training time only: the reports on the way not counted
        while pending and trained >= 60 * pending[0]:
            reports.append(evaluate(steps, trained))
            pending.pop(0)
            if on_report is not None:
                on_report(reports[-1])
    final = evaluate(steps, trained)
    return {**final, "reports": reports, "wall_minutes": round((time.perf_counter() - t0) / 60, 2),
            "cnn_trained": train_cnn, "labels": "dense" if dense else "one cell per attribute"}


class CropNet(nn.Module):
    """Three 3x3 layers and a max over the crop: an object-centred crop -> its shape's logits."""

    def __init__(self, size: int):
        super().__init__()
        self.net = nn.Sequential(nn.Conv2d(3, 16, 3, padding=1), nn.ReLU(), nn.Conv2d(16, 32, 3, padding=1), nn.ReLU(),
                                 nn.Conv2d(32, 32, 3, padding=1), nn.ReLU())
        self.out = nn.Linear(32, len(SHAPES))

    def forward(self, x):
        x = (x.permute(0, 3, 1, 2).float() - 128.0) / 64.0
        return self.out(self.net(x).amax((2, 3)))


def crops(views, objs, cells, size: int):
    """Object-centred crops (size x size px) of every visible object, and their shape labels."""
    out, labels = [], []
    half = size // 2
    pad = np.pad(views, ((0, 0), (half, half), (half, half), (0, 0)))
    for i, ((xy, specs), cw) in enumerate(zip(objs, cells)):
        # pixel of a world point: the view's centre is cells' mean
        cx, cy = cw[:, 0].mean(), cw[:, 1].mean()
        for (x, y), o in zip(xy, specs):
            col = int(round(SCENE_SIZE / 2 + (x - cx) * SCENE_PPM))
            row = int(round(SCENE_SIZE / 2 - (y - cy) * SCENE_PPM))
            out.append(pad[i, row:row + size, col:col + size])
            labels.append(SHAPES.index(o["shape"]))
    return np.stack(out), np.array(labels), [o["size"] for _, specs in objs for o in specs]


def run_crops(minutes: float, train, test, size: int = 24) -> dict:
    x, y, _ = crops(train.views, train.objects, train.cells, size)
    tx, ty, tsize = crops(test.views, test.objects, test.cells, size)
    net = CropNet(size)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    rng = np.random.default_rng(0)
    t0, steps = time.perf_counter(), 0
    while time.perf_counter() - t0 < 60 * minutes:
        idx = rng.choice(len(x), min(128, len(x)), replace=False)
        loss = nn.functional.cross_entropy(net(torch.from_numpy(x[idx])), torch.from_numpy(y[idx]))
        opt.zero_grad()
        loss.backward()
        opt.step()
        steps += 1
    with torch.no_grad():
        scores = torch.cat([net(torch.from_numpy(tx[k:k + 256])) for k in range(0, len(tx), 256)])
    ok = scores.argmax(1).numpy() == ty
    small = np.array([s == "small" for s in tsize])
    return {"shape": {"accuracy": round(float(ok.mean()), 4), "small": round(float(ok[small].mean()), 4),
                      "big": round(float(ok[~small].mean()), 4), "chance": round(1 / len(SHAPES), 4), "n": len(ok)},
            "localisation": crop_localisation(torch.log_softmax(scores, 1), test.objects, test.cells),
            "crop_px": size, "steps": steps, "minutes": round((time.perf_counter() - t0) / 60, 2)}


def crop_localisation(log_p: torch.Tensor, objs, cells) -> dict:
    """The map probes' question asked of the crop classifier, the objects' places given: for
    each map and each shape exactly one visible object has, is that object the one the classifier
    rates most likely to be of that shape? (log_p: per crop, in crops()'s order.)"""
    _, which = targets(objs, cells)
    hits, chance, k = [], [], 0
    for i, (xy, _) in enumerate(objs):
        lp = log_p[k:k + len(xy)]
        k += len(xy)
        for a, (field, _) in enumerate(ATTRS[:len(SHAPES)]):
            if which[i, a] >= 0:
                hits.append(int(lp[:, a].argmax()) == which[i, a])
                chance.append(1.0 / len(xy))
    return {"accuracy": round(float(np.mean(hits)), 4), "chance": round(float(np.mean(chance)), 4), "n": len(hits)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", help="a model folder: probe its CNN's features, frozen")
    ap.add_argument("--cnn", choices=sorted(CNNS), help="an architecture from langrrt.models.cnn.CNNS, freshly initialised")
    ap.add_argument("--train-cnn", action="store_true", help="train the CNN with the probes (on the labels)")
    ap.add_argument("--crops", action="store_true", help="the object-centred crop classifier instead")
    ap.add_argument("--dense-labels", action="store_true",
                    help="train on every object's cell at once (its shape and colour, or nothing), not one cell "
                         "per (map, attribute): is the sparse signal, not the CNN, what limits it?")
    ap.add_argument("--minutes", type=float, default=2.0, help="training minutes (the reports on the way not counted)")
    ap.add_argument("--report-at", type=float, nargs="*", default=[], metavar="MIN",
                    help="also report the held-out accuracy (and the steps) after these minutes of training")
    ap.add_argument("--save-cnn", metavar="FILE", help="write the trained CNN's state (langrrt train --backbone FILE)")
    ap.add_argument("--train-maps", type=int, default=3000)
    ap.add_argument("--test-maps", type=int, default=400)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    train, test = load_maps("train", 1, args.train_maps), load_maps("test", 2, args.test_maps)
    if args.crops:
        result = {"probe": "crops", **run_crops(args.minutes, train, test)}
    else:
        if args.model:
            from langrrt.models.loading import load_model

            cnn, what = load_model(args.model).cnn, f"model {args.model}"
        elif args.cnn:
            cnn, what = CNNS[args.cnn](), f"cnn {args.cnn}"
        else:
            ap.error("give --model, --cnn or --crops")
        for p in cnn.parameters():
            p.requires_grad_(args.train_cnn)
        def save(report: dict) -> None:  # the CNN as trained so far, a backbone for langrrt train
            if args.save_cnn:
                save_backbone(cnn, args.save_cnn, {"cnn": args.cnn or "", "probe": report,
                                                   "train_maps": args.train_maps, "labels": "dense" if args.dense_labels else "single"})

        result = {"probe": what, **run_probe(cnn, args.train_cnn, args.minutes, train, test,
                                             dense=args.dense_labels, report_at=args.report_at, on_report=save)}
        save(result)
    result.update(train_maps=args.train_maps, test_maps=args.test_maps)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
