"""The scene-view networks (issue: grounding): the compositional network and BoW on the whole map.

The view. Every tree node sees every object: the C++ scene view (`World.observe_scene`: the whole
map north up at 20 px/m, 256 x 256, without the robot) goes through a light CNN once per
*arrangement* of objects, lids and door (`State.scene_key`, C++), so nodes that move nothing reuse their
parent's features. The robot reaches the network as four planes appended per node: each cell's
position in the robot's frame (forward, left, in units of 5 m) and the proprioception (opening,
holding). F is then (C, 32, 32), a cell 0.4 m.

The words. A word module is the paper's: an attention network over F weighted by each child's
map plus the word's hidden state, and a GRU fed F pooled under its map. The maps are softmax
distributions over the cells (a child's map enters its parent in log space, so a word starts
from what it modifies and learns what to add). The proposal head reads the root's map through
its centroid in the robot's frame — the direction to the attended place and its distance — and
the root's hidden state: the mean translation is a learned gain (from the hidden state; negative
for leave) times the unit direction to the centroid, plus a residual. The likelihood's gradient
then lands on the attention logits directly.

Batched across trees. `SceneNet.forward_frames` evaluates any number of (plan, features, hidden)
frames at once: each (word, arity) module runs once per tree level on all its occurrences in the
batch, so a batch of mixed commands costs a few dozen module calls, not one per word per tree.
"""

from __future__ import annotations

import math
from typing import List, Sequence

import numpy as np
import torch
from torch import Tensor, nn

from .. import _core
from .networks import WORD_ARITIES, Output, Plan, module_key

SCENE_SIZE = 256  #: scene view pixels a side
SCENE_PPM = 20.0  #: its scale, px per metre (12.8 m a side)
GRID = 32  #: F is GRID x GRID (0.4 m a cell)
C_SCENE = 32  #: learned channels of the scene features
C_ROBOT = 4  #: per-node planes: cell position in the robot frame (2), opening, holding
C_F = C_SCENE + C_ROBOT
HIDDEN = 64
ATTENTION = 16
COORD_SCALE = 5.0  #: metres per unit of the robot-frame planes
_C = _core.constants()
STEP = _C["max_step"]
_MAX_OPENING = _C["max_opening"]


def cell_world(centre: tuple[float, float], grid: int = GRID, size: int = SCENE_SIZE, ppm: float = SCENE_PPM) -> np.ndarray:
    """(grid * grid, 2) world (x, y) of each cell's centre, row-major, row 0 at the top (north)."""
    half = size / 2 / ppm
    c = (np.arange(grid) + 0.5) / grid * 2.0 - 1.0
    xs, ys = np.meshgrid(c * half, -c * half)
    return np.stack([centre[0] + xs.ravel(), centre[1] + ys.ravel()], 1).astype(np.float32)


def robot_planes(cells: Tensor, pose: Tensor, proprio: Tensor) -> Tensor:
    """cells (N, G*G, 2) world, pose (N, 3), proprio (N, 2) -> (N, 4, G, G)."""
    dx = cells[..., 0] - pose[:, None, 0]
    dy = cells[..., 1] - pose[:, None, 1]
    c, s = torch.cos(pose[:, 2])[:, None], torch.sin(pose[:, 2])[:, None]
    fwd, left = (c * dx + s * dy) / COORD_SCALE, (-s * dx + c * dy) / COORD_SCALE
    n, g2 = fwd.shape
    g = int(round(math.sqrt(g2)))
    p = proprio[:, :, None].expand(-1, -1, g2)
    return torch.cat([fwd[:, None], left[:, None], p], 1).view(n, 4, g, g)


class SceneCNN(nn.Module):
    """Scene view (B, 256, 256, 3) uint8 -> (B, 32, 32, 32): a 4x4 patch embedding of the full-
    resolution image (no pooling first: objects are 4-6 px), then two 3x3 convolutions."""

    def __init__(self):
        super().__init__()
        self.patch = nn.Conv2d(3, 24, 4, stride=4)
        self.down = nn.Conv2d(24, C_SCENE, 3, stride=2, padding=1)
        self.mix = nn.Conv2d(C_SCENE, C_SCENE, 3, padding=1)

    def forward(self, image: Tensor) -> Tensor:
        x = (image.permute(0, 3, 1, 2).float() - 128.0) / 64.0
        x = torch.relu(self.patch(x))
        x = torch.relu(self.down(x))
        return torch.relu(self.mix(x))


class SoftWord(nn.Module):
    """A word module with a softmax map. Its 1x1 convolutions over F are linear, so their scene
    part is computed once per (word, arrangement) (`project`) and their robot-plane part per node
    (`node`): conv(F * m) = m * (W F) + b for a child's map m."""

    def __init__(self, arity: int):
        super().__init__()
        self.arity = arity
        self.inputs = nn.Conv2d(C_F, ATTENTION * (1 + arity), 1)  # F itself, then F under each child's map
        self.from_hidden = nn.Linear(HIDDEN, ATTENTION)
        self.out = nn.Conv2d(ATTENTION, 1, 1)
        self.cell = nn.GRUCell(C_F, HIDDEN)
        for name, p in self.cell.named_parameters():
            if "weight_hh" in name:
                for k in range(3):
                    nn.init.orthogonal_(p.data[k * HIDDEN:(k + 1) * HIDDEN])

    def project(self, scene: Tensor) -> Tensor:
        """scene features (U, C_SCENE, G, G) -> their part of every input convolution (U, A(1+arity), G, G)."""
        return nn.functional.conv2d(scene, self.inputs.weight[:, :C_SCENE])

    def node(self, projected: Tensor, planes: Tensor, scene: Tensor, child_logmaps: List[Tensor], h: Tensor):
        """projected (B, A(1+arity), G, G) (this node's arrangement), planes (B, 4, G, G), scene
        features (B, C_SCENE, G*G), child log-maps [(B, G*G)], h (B, H) -> (log-map (B, G*G), new h)."""
        b, _, g, _ = projected.shape
        y = projected + nn.functional.conv2d(planes, self.inputs.weight[:, C_SCENE:], self.inputs.bias)
        z = y[:, :ATTENTION] + self.from_hidden(h)[:, :, None, None]
        for i in range(self.arity):
            m = child_logmaps[i].exp().view(b, 1, g, g) * float(g * g)
            z = z + m * (y[:, ATTENTION * (i + 1):ATTENTION * (i + 2)] - self.inputs.bias[ATTENTION * (i + 1):ATTENTION * (i + 2), None, None]) \
                + self.inputs.bias[ATTENTION * (i + 1):ATTENTION * (i + 2), None, None]
        logits = self.out(torch.relu(z)).view(b, g * g)
        if self.arity > 0:
            logits = logits + child_logmaps[0]
        logmap = torch.log_softmax(logits, 1)
        a = logmap.exp()[:, :, None]
        pooled = torch.cat([torch.bmm(scene, a), torch.bmm(planes.view(b, C_ROBOT, g * g), a)], 1).squeeze(2)
        return logmap, self.cell(pooled, h)

    def forward(self, f: Tensor, child_logmaps: List[Tensor], h: Tensor):
        """f (B, C_F, G, G) -> (log-map, new h): `project` and `node` in one."""
        b, c, g, _ = f.shape
        return self.node(self.project(f[:, :C_SCENE]), f[:, C_SCENE:], f[:, :C_SCENE].reshape(b, C_SCENE, g * g),
                         child_logmaps, h)


class CentroidHead(nn.Module):
    """Root map + hidden -> the proposal; the move's mean is gain(h) x the unit direction to the
    map's centroid in the robot frame, plus a residual. It also reads the centroid's distance and
    bearing and the proprioception (what the stop probability needs most: is the robot there, does
    it hold something)."""

    def __init__(self):
        super().__init__()
        self.linear = nn.Linear(HIDDEN + 6, 11)
        with torch.no_grad():
            self.linear.weight[10].zero_()
            self.linear.bias[10] = 1.0  # the gain: a full step towards the attended place at first
            self.linear.weight[0:2].zero_()
            self.linear.bias[0:2] = 0.0

    def forward(self, h: Tensor, logmap: Tensor, planes: Tensor):
        """planes (B, 4, G, G): the robot-frame coordinates are planes 0 and 1."""
        b = h.shape[0]
        a = logmap.exp()
        fwd = (a * planes[:, 0].reshape(b, -1)).sum(1) * COORD_SCALE
        left = (a * planes[:, 1].reshape(b, -1)).sum(1) * COORD_SCALE
        dist = torch.sqrt(fwd * fwd + left * left + STEP * STEP)
        ux, uy = fwd / dist, left / dist
        angle = torch.atan2(left, fwd)
        proprio = planes[:, 2:4, 0, 0]  # opening, holding: constant planes
        y = self.linear(torch.cat([h, ux[:, None], uy[:, None], dist[:, None] / COORD_SCALE, angle[:, None] / math.pi,
                                   proprio], 1))
        gain = y[:, 10]
        mean = torch.stack([gain * ux + y[:, 0], gain * uy + y[:, 1], y[:, 2]], 1)
        return mean, y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], y[:, 9]


class SceneNet(nn.Module):
    """The compositional network (arch 'compositional') or BoW (arch 'bow') on the scene view."""

    view = "scene"

    def __init__(self, arch: str = "compositional"):
        super().__init__()
        self.arch = arch
        self.cnn = SceneCNN()
        if arch == "compositional":
            self.words = nn.ModuleDict({module_key(w, a).replace("/", "_"): SoftWord(a) for w, a in WORD_ARITIES})
            self.head = CentroidHead()
        elif arch == "bow":
            words = sorted({w for w, _ in WORD_ARITIES})
            self.words = nn.ModuleDict({w: SoftWord(0) for w in words})
            self.heads = nn.ModuleDict({w: CentroidHead() for w in words})
        else:
            raise ValueError(f"arch: unknown architecture {arch!r} (expected compositional, bow)")

    def initial_hidden(self, plan: Plan, batch: int) -> Tensor:
        return torch.zeros(plan.words, batch, HIDDEN)

    def _module(self, key: str) -> nn.Module:
        return self.words[key.replace("/", "_")] if self.arch == "compositional" else self.words[key.split("/")[0]]

    def forward_frames(self, plans: Sequence[Plan], scene_features: Tensor, feature_index: Tensor, planes: Tensor,
                       hidden: List[Tensor], projections: dict | None = None) -> List[Output]:
        """plans[i] on frame i: scene features (S, C, G, G) picked by feature_index (N,), robot
        planes (N, 4, G, G), hidden[i] (words_i, H). Returns one Output per frame (batch 1).
        `projections`, at inference, caches each (word, arrangement)'s scene projection across calls."""
        n = len(plans)
        g = scene_features.shape[-1]
        planes = planes.detach()  # inputs: no gradient to carry back through the gathers below
        # Global node list: (frame, position in plan), its level (height) and module key.
        nodes, level = [], []
        offsets = []
        for i, p in enumerate(plans):
            offsets.append(len(nodes))
            heights = []
            for j, key in enumerate(p.keys):
                kids = p.children[j] if self.arch == "compositional" else ()
                heights.append(0 if not kids else 1 + max(heights[k] for k in kids))
                nodes.append((i, j, key, kids))
                level.append(heights[-1])
        logmaps: List[Tensor | None] = [None] * len(nodes)
        new_h: List[Tensor | None] = [None] * len(nodes)
        for lv in range(max(level) + 1 if level else 0):
            groups: dict[str, list[int]] = {}
            for k, (i, j, key, kids) in enumerate(nodes):
                if level[k] == lv:
                    groups.setdefault(key, []).append(k)
            for key, ks in groups.items():
                frames = torch.tensor([nodes[k][0] for k in ks])
                arity = len(nodes[ks[0]][3])
                child = [torch.stack([logmaps[offsets[nodes[k][0]] + nodes[k][3][c]] for k in ks]) for c in range(arity)]
                h = torch.stack([hidden[nodes[k][0]][nodes[k][1]] for k in ks])
                module = self._module(key)
                # The scene features of these nodes' arrangements, gathered once: the convolutions'
                # scene part runs once per arrangement, the pooling reads them per node.
                scenes, where = torch.unique(feature_index[frames], return_inverse=True)
                sf = scene_features.index_select(0, scenes)
                if projections is None:
                    projected = module.project(sf)
                else:
                    cached = projections.setdefault(key, {})
                    missing = [i for i, u in enumerate(scenes.tolist()) if u not in cached]
                    if missing:
                        fresh = module.project(sf[missing])
                        for i, f_ in zip(missing, fresh):
                            cached[int(scenes[i])] = f_
                    projected = torch.stack([cached[u] for u in scenes.tolist()])
                lm, hh = module.node(projected.index_select(0, where), planes[frames],
                                     sf.view(len(scenes), C_SCENE, g * g).index_select(0, where), child, h)
                for k, l, hn in zip(ks, lm.unbind(0), hh.unbind(0)):
                    logmaps[k], new_h[k] = l, hn
        outs = []
        if self.arch == "compositional":
            roots = [offsets[i] + plans[i].words - 1 for i in range(n)]
            mean, log_std, grip, stop = self.head(torch.stack([new_h[k] for k in roots]),
                                                  torch.stack([logmaps[k] for k in roots]), planes)
            for i in range(n):
                o = offsets[i]
                w = plans[i].words
                outs.append(Output(mean[i:i + 1], log_std[i:i + 1], grip[i:i + 1], stop[i:i + 1],
                                   torch.stack(new_h[o:o + w])[:, None], [logmaps[o + j].exp()[None] for j in range(w)]))
            return outs
        # BoW: each word's own head, combined as a product of experts per frame.
        by_word: dict[str, list[int]] = {}
        for k, (i, j, key, _) in enumerate(nodes):
            by_word.setdefault(key.split("/")[0], []).append(k)
        res: List = [None] * len(nodes)
        for word, ks in by_word.items():
            fr = torch.tensor([nodes[k][0] for k in ks])
            r = self.heads[word](torch.stack([new_h[k] for k in ks]), torch.stack([logmaps[k] for k in ks]), planes[fr])
            for k, parts in zip(ks, zip(*(t.unbind(0) for t in r))):
                res[k] = parts
        for i in range(n):
            o, w = offsets[i], plans[i].words
            mean, log_std, grip, stop = zip(*res[o:o + w])
            prec = torch.exp(-2.0 * torch.stack(log_std))
            m = (prec * torch.stack(mean)).sum(0) / prec.sum(0)
            outs.append(Output(m[None], (-0.5 * torch.log(prec.sum(0)))[None], torch.stack(grip).sum(0)[None],
                               torch.stack(stop).sum(0)[None], torch.stack(new_h[o:o + w])[:, None],
                               [logmaps[o + j].exp()[None] for j in range(w)]))
        return outs


def scene_world_tensors(world: _core.World) -> Tensor:
    """(G*G, 2) world positions of the scene grid's cells for this map."""
    return torch.from_numpy(cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM)))


def proprio_of(state) -> list[float]:
    return [state.opening / _MAX_OPENING, 0.0 if state.holding_index is None else 1.0]


__all__ = ["C_F", "CentroidHead", "GRID", "SCENE_PPM", "SCENE_SIZE", "SceneCache", "SceneCNN", "SceneNet", "SoftWord",
           "cell_world", "proprio_of", "robot_planes", "scene_world_tensors"]


class SceneCache:
    """Scene features per arrangement for one map, computed when first seen: tree nodes that move
    nothing share their parent's."""

    def __init__(self, net: SceneNet, world: _core.World):
        self.net, self.world = net, world
        self.cells = scene_world_tensors(world)
        self.index: dict[bytes, int] = {}  # arrangement (State.scene_key) -> row of the features
        self.projections: dict = {}  # (word, arrangement) -> the word's scene projection
        self._buffer: Tensor | None = None  # the features, one row per arrangement, with room to grow

    @torch.no_grad()
    def lookup(self, states) -> Tensor:
        """Rows of `features()` for each state, new arrangements computed in one batch."""
        keys = [s.scene_key() for s in states]
        fresh = {k: s for k, s in zip(keys, states) if k not in self.index}
        if fresh:
            images = torch.from_numpy(np.stack([self.world.observe_scene(s, SCENE_SIZE, SCENE_PPM) for s in fresh.values()]))
            feats = self.net.cnn(images)
            n = len(self.index)
            if self._buffer is None or self._buffer.shape[0] < n + len(feats):  # grow by doubling: no copy per node
                grown = torch.empty((max(16, 2 * (n + len(feats))),) + tuple(feats.shape[1:]))
                if self._buffer is not None:
                    grown[:n] = self._buffer[:n]
                self._buffer = grown
            self._buffer[n:n + len(feats)] = feats
            for j, k in enumerate(fresh):
                self.index[k] = n + j
        return torch.tensor([self.index[k] for k in keys])

    def features(self) -> Tensor:
        return self._buffer[:len(self.index)]

    @torch.no_grad()
    def step(self, plans, states, hidden) -> list:
        """The network on (plan, state, hidden) triples: one Output each."""
        idx = self.lookup(states)
        pose = torch.tensor([s.robot_pose for s in states], dtype=torch.float32)
        prop = torch.tensor([proprio_of(s) for s in states], dtype=torch.float32)
        planes = robot_planes(self.cells[None].expand(len(states), -1, -1), pose, prop)
        return self.net.forward_frames(plans, self.features(), idx, planes, hidden, self.projections)
