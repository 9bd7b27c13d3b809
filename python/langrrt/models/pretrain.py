"""A vision backbone pretrained on the world's own labels (issue: grounding), an option before the
lexicon trains, as a vision backbone is pretrained on labelled images.

The scene CNN learns, at the cell nearest each visible object's centre, that object's shape,
colour and size, and "no object" at every other cell (1x1 read-outs, a cross-entropy per
attribute over every cell of the grid: dense labels). The maps are the train split's, generated
from a seed; the labels come from the maps alone. The words never see which word means which
object: after this the network trains from (command, path) pairs only, with the backbone frozen
or at a lower learning rate (`SceneTrainConfig.backbone_lr_scale`).

benchmarks/feature_probe.py reads the same head as its dense-label localisation probe.
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch
from torch import Tensor, nn

from .. import _core
from ..io import write_atomic
from ..episodes.maps import generate_map
from ..shapes import COLORS, SHAPES, SIZES
from .view import GRID, SCENE_PPM, SCENE_SIZE, cell_world

#: The attributes labelled at each object's cell, in the label tensor's order.
LABELLED = (("shape", SHAPES), ("color", COLORS), ("size", SIZES))
#: The localisation probes' questions: where is the one visible object of this shape, or colour?
ATTRS = [("shape", s) for s in SHAPES] + [("color", c) for c in COLORS]


@dataclass
class LabelledMaps:
    """Scene views of maps' initial states and what lies at each cell."""

    views: np.ndarray  #: (N, S, S, 3) uint8
    labels: np.ndarray  #: (N, len(LABELLED), G * G) int64: the attribute's index, or len(values) ("no object")
    objects: list  #: per map: the visible objects' centres (n, 2) and their specs
    cells: list  #: per map: the cells' world centres (G * G, 2)


def load_labelled_maps(split: str, seed: int, count: int, progress: Callable | None = None) -> LabelledMaps:
    """The first `count` maps of (split, seed): their initial scene views and dense labels."""
    views, objs, cells = [], [], []
    for i in (progress or (lambda r: r))(range(count)):
        m = generate_map(split, seed, i)
        world = _core.World(m)
        s = world.initial_state()
        views.append(world.observe_scene(s, SCENE_SIZE, SCENE_PPM))
        vis = [k for k, o in enumerate(m["objects"]) if o["inside"] is None]
        objs.append((np.asarray(s.object_poses)[vis, :2], [m["objects"][k] for k in vis]))
        cells.append(cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID))
    return LabelledMaps(np.stack(views), cell_labels(objs, cells), objs, cells)


def cell_labels(objs, cells) -> np.ndarray:
    """(N, len(LABELLED), G*G): each object's attributes at the one cell nearest its centre, the
    no-object class (each attribute's last) elsewhere."""
    out = np.empty((len(objs), len(LABELLED), GRID * GRID), dtype=np.int64)
    for a, (_, values) in enumerate(LABELLED):
        out[:, a] = len(values)
    for i, ((xy, specs), cw) in enumerate(zip(objs, cells)):
        for k, o in enumerate(specs):
            c = int(np.argmin(np.hypot(cw[:, 0] - xy[k, 0], cw[:, 1] - xy[k, 1])))
            for a, (field, values) in enumerate(LABELLED):
                out[i, a, c] = values.index(o[field])
    return out


class LabelHead(nn.Module):
    """Per cell, each labelled attribute of what lies there, or nothing: a 1x1 convolution per
    attribute on the scene features (B, C, G, G)."""

    def __init__(self, channels: int):
        super().__init__()
        self.heads = nn.ModuleList(nn.Conv2d(channels, len(values) + 1, 1) for _, values in LABELLED)

    def loss(self, features: Tensor, labels: Tensor) -> Tensor:
        """The summed cross-entropies, each averaged over the cells; labels (B, len(LABELLED), G*G)."""
        terms = [nn.functional.cross_entropy(h(features).flatten(2), labels[:, a]) for a, h in enumerate(self.heads)]
        return torch.stack(terms).sum()

    def log_probs(self, features: Tensor, attribute: str) -> Tensor:
        """(B, len(values), G*G): the log-probability that each cell holds an object of each value
        of `attribute` (the no-object class dropped): a localisation map per value."""
        a = [f for f, _ in LABELLED].index(attribute)
        return torch.log_softmax(self.heads[a](features), 1)[:, :-1].flatten(2)


def targets(objs, cells):
    """(N, A) target cell per map and attribute, -1 where not exactly one visible object has it;
    and (N, A) that object's index among the map's visible objects."""
    n = len(objs)
    cell, which = np.full((n, len(ATTRS)), -1), np.full((n, len(ATTRS)), -1)
    for i, ((xy, specs), cw) in enumerate(zip(objs, cells)):
        for a, (field, value) in enumerate(ATTRS):
            ks = [k for k, o in enumerate(specs) if o[field] == value]
            if len(ks) == 1:
                k = ks[0]
                cell[i, a] = int(np.argmin(np.hypot(cw[:, 0] - xy[k, 0], cw[:, 1] - xy[k, 1])))
                which[i, a] = k
    return cell, which


def accuracy(logits: torch.Tensor, objs, cells, which) -> dict:
    """Per attribute kind: the share of (map, attribute) pairs whose argmax cell is nearest the object; chance beside."""
    peak = logits.argmax(-1).numpy()  # (N, A)
    hits: dict[str, list] = {"shape": [], "color": []}
    chance: dict[str, list] = {"shape": [], "color": []}
    for i, ((xy, _), cw) in enumerate(zip(objs, cells)):
        for a, (field, _) in enumerate(ATTRS):
            if which[i, a] < 0:
                continue
            p = cw[peak[i, a]]
            hits[field].append(int(np.argmin(np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1]))) == which[i, a])
            chance[field].append(1.0 / len(xy))
    return {k: {"accuracy": round(float(np.mean(v)), 4), "chance": round(float(np.mean(chance[k])), 4), "n": len(v)}
            for k, v in hits.items()}


def head_logits(head: LabelHead, features: Tensor) -> Tensor:
    """(B, len(ATTRS), G*G): the label head's localisation maps, in ATTRS order."""
    return torch.cat([head.log_probs(features, "shape"), head.log_probs(features, "color")], 1)


def localisation(cnn: nn.Module, head: LabelHead, maps: LabelledMaps) -> dict:
    """The probes' held-out figure for a pretrained backbone: on `maps`, per attribute kind, the
    share of (map, attribute) pairs with one visible object of it whose map peaks nearest it."""
    _, which = targets(maps.objects, maps.cells)
    with torch.no_grad():
        logits = torch.cat([head_logits(head, cnn(torch.from_numpy(maps.views[k:k + 64])))
                            for k in range(0, len(maps.views), 64)])
    return accuracy(logits, maps.objects, maps.cells, which)


def feature_channels(cnn: nn.Module) -> int:
    with torch.no_grad():
        return int(cnn(torch.zeros(1, SCENE_SIZE, SCENE_SIZE, 3, dtype=torch.uint8)).shape[1])


def pretrain_backbone(cnn: nn.Module, maps: LabelledMaps, minutes: float, head: LabelHead | None = None,
                      lr: float = 3e-3, batch: int = 32, seed: int = 0, max_steps: int | None = None,
                      on_step: Callable[[int, float], None] | None = None) -> tuple[LabelHead, int]:
    """Train `cnn` and a LabelHead on the maps' dense labels for `minutes` (or `max_steps`); returns
    the head and the steps taken. `on_step(steps, elapsed_seconds)` is called after each step."""
    head = head or LabelHead(feature_channels(cnn))
    opt = torch.optim.Adam(list(cnn.parameters()) + list(head.parameters()), lr=lr)
    labels = torch.from_numpy(maps.labels)
    rng = np.random.default_rng(seed)
    t0, steps = time.perf_counter(), 0
    while time.perf_counter() - t0 < 60 * minutes and (max_steps is None or steps < max_steps):
        idx = rng.choice(len(maps.views), min(batch, len(maps.views)), replace=False)
        loss = head.loss(cnn(torch.from_numpy(maps.views[idx])), labels[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        steps += 1
        if on_step is not None:
            on_step(steps, time.perf_counter() - t0)
    return head, steps


#: What a backbone file holds: {"format", "cnn" (its name in CNNS), "state" (its state_dict), "info"},
#: and "head" (the LabelHead's state_dict) where it was pretrained with one.
BACKBONE_FORMAT = 1


def save_backbone(cnn: nn.Module, path: str, info: dict, head: LabelHead | None = None) -> None:
    """Write a (pretrained) scene CNN's weights, and its label head's, atomically, for `langrrt
    train --backbone`."""
    buf = io.BytesIO()
    data = {"format": BACKBONE_FORMAT, "cnn": info.get("cnn", ""), "state": cnn.state_dict(), "info": info}
    if head is not None:
        data["head"] = head.state_dict()
    torch.save(data, buf)
    write_atomic(path, buf.getvalue())


def load_backbone(path: str, cnn_name: str) -> dict:
    """A backbone file's contents, checked against the CNN it is to be loaded into (ValueError if not it)."""
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 (torch.load raises many kinds on a file that is not its own)
        raise ValueError(f"--backbone {path}: cannot read it ({str(e).splitlines()[0] if str(e) else type(e).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != BACKBONE_FORMAT:
        raise ValueError(f"--backbone {path}: not a backbone file (write one with feature_probe.py --save-cnn "
                         "or langrrt train --pretrain-minutes)")
    from .cnn import CNNS

    wanted = getattr(CNNS[cnn_name], "BACKBONE", cnn_name)  # (a CNN built on another's backbone names it)
    if data["cnn"] and data["cnn"] != wanted:
        raise ValueError(f"--backbone {path}: it holds a '{data['cnn']}' CNN, the training's is '{cnn_name}' (--cnn)")
    if hasattr(CNNS[cnn_name], "BACKBONE") and "head" not in data:
        raise ValueError(f"--backbone {path}: --cnn {cnn_name} reads the backbone's label head, and this file holds "
                         "none (a --pretrain-minutes run's OUT/backbone.pt holds one)")
    return data


def load_into(cnn: nn.Module, data: dict) -> None:
    """A backbone file's weights (load_backbone's) into `cnn`, and its label head into a CNN that
    reads one (cnn.LabelledSparseCNN's `labels`)."""
    labels = getattr(cnn, "labels", None)
    if labels is None:
        cnn.load_state_dict(data["state"])
        return
    labels.load_state_dict({k.split(".", 1)[1]: v for k, v in data["head"].items()})
    missing, unexpected = cnn.load_state_dict(data["state"], strict=False)
    assert not unexpected and all(k.startswith("labels.") for k in missing), (missing, unexpected)
