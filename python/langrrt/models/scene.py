"""The scene-view networks (issue: grounding): the compositional network and BoW on the whole map.

The view. Every tree node sees every object: the C++ scene view (`World.observe_scene`: the whole
map north up at 20 px/m, 256 x 256, without the robot) goes through a light CNN once per
*arrangement* of objects, lids and door (`State.scene_key`, C++), so nodes that move nothing reuse their
parent's features. F is (32, 32, 32), a cell 0.4 m. The robot reaches every word through its
GRU's input: where the word's map lies in the robot's frame (forward, left, in units of 5 m; the
map's centroid, what pooling the frame's coordinate planes under the map gives) and the
proprioception (opening, holding).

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
With every hidden state zero (training's frames stage) a map depends only on the command and the
arrangement, so the maps are computed once per distinct pair, whatever the frames' robot poses.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence

import numpy as np
import torch
from torch import Tensor, nn

from .. import _core
from .networks import WORD_ARITIES, Output, Plan, module_key

SCENE_SIZE = 256  #: scene view pixels a side
SCENE_PPM = 20.0  #: its scale, px per metre (12.8 m a side)
GRID = 32  #: F is GRID x GRID (0.4 m a cell)
C_SCENE = 32  #: learned channels of the scene features
C_ROBOT = 4  #: what a word's GRU reads of the robot: its map's centroid in the robot frame (2), opening, holding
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


#: (G*G, 2) each cell's offset from the view's centre (m): a map's cells are its centre plus these.
CELL_OFFSETS = torch.from_numpy(cell_world((0.0, 0.0)))


def robot_frame(points: Tensor, pose: Tensor) -> Tensor:
    """World points (N, 2), robot poses (N, 3) -> the points in the robot's frame (N, 2): (forward, left) in metres."""
    dx, dy = points[:, 0] - pose[:, 0], points[:, 1] - pose[:, 1]
    c, s = torch.cos(pose[:, 2]), torch.sin(pose[:, 2])
    return torch.stack([c * dx + s * dy, -s * dx + c * dy], 1)


class SceneCNN(nn.Module):
    """Scene view (B, 256, 256, 3) uint8 -> (B, 32, 32, 32): a 4x4 patch embedding of the full-
    resolution image (no pooling first: objects are 4-6 px), then two 3x3 convolutions."""

    def __init__(self):
        super().__init__()
        self.patch = nn.Conv2d(3, 24, 4, stride=4)
        self.down = nn.Conv2d(24, C_SCENE, 3, stride=2, padding=1)
        self.mix = nn.Conv2d(C_SCENE, C_SCENE, 3, padding=1)

    def forward(self, image: Tensor) -> Tensor:
        # The input's centring, (x - 128) / 64, folded into the first convolution: one pass fewer
        # over the largest tensor.
        bias = self.patch.bias
        assert bias is not None  # (for TorchScript)
        w = self.patch.weight * (1.0 / 64.0)
        b = bias - 128.0 * w.sum((1, 2, 3))
        if image.stride(0) != image[0].numel():  # numpy's x[None] has batch stride 0: the convolution's
            image = image.new_empty(image.shape).copy_(image)  # rounding depends on it, so one layout always
        x = image.float().permute(0, 3, 1, 2)  # converted in its own layout (a third faster than permuted)
        x = torch.relu(nn.functional.conv2d(x, w, b, stride=4))
        x = torch.relu(self.down(x))
        return torch.relu(self.mix(x))


class SoftWord(nn.Module):
    """A word module with a softmax map: an attention network over the scene features, each
    child's map and the word's hidden state; a GRU fed the features pooled under its map. Its
    1x1 convolutions are linear, so their scene part is computed once per (word, arrangement)
    (`project`): conv(F * m) = m * (W F) + b for a child's map m. The robot enters through the
    GRU's input (where the attended place lies in the robot's frame, the proprioception) and so
    through the hidden state, not through the map directly: with the hidden state zero, a map
    depends on the command and the arrangement alone, and is computed once for all the frames
    that share them."""

    def __init__(self, arity: int):
        super().__init__()
        self.arity = arity
        self.att = ATTENTION  #: attention channels (an attribute: TorchScript reads no globals)
        self.inputs = nn.Conv2d(C_SCENE, ATTENTION * (1 + arity), 1)  # F itself, then F under each child's map
        self.from_hidden = nn.Linear(HIDDEN, ATTENTION)
        self.out = nn.Conv2d(ATTENTION, 1, 1)
        self.cell = nn.GRUCell(C_F, HIDDEN)
        for name, p in self.cell.named_parameters():
            if "weight_hh" in name:
                for k in range(3):
                    nn.init.orthogonal_(p.data[k * HIDDEN:(k + 1) * HIDDEN])

    @torch.jit.export
    def project(self, scene: Tensor) -> Tensor:
        """scene features (U, C_SCENE, H, W) -> their part of every input convolution (U, A(1+arity), H*W)
        (H, W: the grid, or a window of it)."""
        u, c = scene.shape[0], scene.shape[1]
        return torch.matmul(self.inputs.weight.view(-1, c), scene.reshape(u, c, -1))

    @torch.jit.export
    def attend(self, projected: Tensor, child_logmaps: List[Tensor], h: Optional[Tensor]) -> Tensor:
        """projected (B, A(1+arity), G*G), child log-maps [(B, G*G)], h (B, H) or None (zero)
        -> this word's log-map (B, G*G)."""
        in_bias, out_bias = self.inputs.bias, self.out.bias
        assert in_bias is not None and out_bias is not None  # (for TorchScript: convolutions with biases)
        bias = in_bias.unsqueeze(1)
        hb = self.from_hidden.bias if h is None else nn.functional.linear(h, self.from_hidden.weight, self.from_hidden.bias)
        z = projected[:, :self.att] + (bias[:self.att] + hb.unsqueeze(-1))
        for i in range(self.arity):
            lo, hi = self.att * (i + 1), self.att * (i + 2)
            m = child_logmaps[i].exp().unsqueeze(1) * float(projected.shape[-1])
            z = z + m * projected[:, lo:hi] + bias[lo:hi]
        logits = torch.matmul(self.out.weight.view(1, self.att), torch.relu(z)).squeeze(1) + out_bias
        if self.arity > 0:
            logits = logits + child_logmaps[0]
        return torch.log_softmax(logits, 1)

    @torch.jit.export
    def gru(self, x: Tensor, h: Tensor) -> Tensor:
        """The word's GRU cell: pooled input (B, C_F), h (B, H) -> new h."""
        return torch.gru_cell(x, h, self.cell.weight_ih, self.cell.weight_hh, self.cell.bias_ih, self.cell.bias_hh)

    @torch.jit.ignore
    def fold(self, projected: Tensor) -> tuple:
        """One arrangement's projection (A(1+arity), G*G) -> what `attend_one` reads: the F term
        with every constant folded in, each child's term, and the weights it applies. Cached per
        (word, arrangement)."""
        a = ATTENTION
        bias = self.inputs.bias[:, None]
        base = projected[:a] + bias[:a] + self.from_hidden.bias[:, None]
        for i in range(self.arity):
            base = base + bias[a * (i + 1):a * (i + 2)]
        kids = tuple(projected[a * (i + 1):a * (i + 2)] for i in range(self.arity))
        return base, kids, self.out.weight.view(1, a), self.from_hidden.weight, torch.ones(projected.shape[-1])

    @torch.jit.ignore
    def fold_window(self, parent: tuple, scene: Tensor, window) -> tuple:
        """`fold` of an arrangement that differs from its parent's only in a window of cells
        (i0, i1, j0, j1): the parent's folded projection with the window's cells projected afresh."""
        i0, i1, j0, j1 = window
        base, kids, _, _, _ = self.fold(self.project(scene[:, i0:i1 + 1, j0:j1 + 1].contiguous()[None])[0])
        return (paste(parent[0], base, window), tuple(paste(p, k, window) for p, k in zip(parent[1], kids))) + parent[2:]

    @torch.jit.ignore
    def attend_one(self, folded: tuple, child_maps: List[Tensor], child_logmaps: List[Tensor], h: Tensor | None) -> Tensor:
        """`attend` for one node from its folded projection: its children's maps and log-maps
        [(1, G*G)], h (1, H) or None -> (1, G*G). The same map in a third of the operations (the
        output convolution's bias is left out: a softmax does not see a constant)."""
        base, kids, out_w, w_h, ones = folded
        z = base if h is None else torch.addr(base, torch.mv(w_h, h[0]), ones)
        for m, p in zip(child_maps, kids):
            z = torch.addcmul(z, m, p, value=float(m.shape[-1]))
        logits = out_w @ torch.relu(z)
        if self.arity > 0:
            logits = logits + child_logmaps[0]
        return torch.log_softmax(logits, 1)


class CentroidHead(nn.Module):
    """Root map + hidden -> the proposal; the move's mean is gain(h) x the unit direction to the
    map's centroid in the robot frame, plus a residual. It also reads the centroid's distance and
    bearing and the proprioception (what the stop probability needs most: is the robot there, does
    it hold something)."""

    def __init__(self):
        super().__init__()
        self.step, self.coord_scale = float(STEP), COORD_SCALE  # attributes: TorchScript reads no globals
        self.linear = nn.Linear(HIDDEN + 6, 11)
        with torch.no_grad():
            self.linear.weight[10].zero_()
            self.linear.bias[10] = 1.0  # the gain: a full step towards the attended place at first
            self.linear.weight[0:2].zero_()
            self.linear.bias[0:2] = 0.0

    def forward(self, h: Tensor, centroid: Tensor, proprio: Tensor):
        """h (B, H), the root map's centroid in the robot frame (B, 2) metres, proprio (B, 2)."""
        fwd, left = centroid[:, 0], centroid[:, 1]
        dist = torch.sqrt(fwd * fwd + left * left + self.step * self.step)
        ux, uy = fwd / dist, left / dist
        angle = torch.atan2(left, fwd)
        y = self.linear(torch.cat([h, ux.unsqueeze(1), uy.unsqueeze(1), dist.unsqueeze(1) / self.coord_scale,
                                   angle.unsqueeze(1) / math.pi, proprio], 1))
        gain = y[:, 10]
        mean = torch.stack([gain * ux + y[:, 0], gain * uy + y[:, 1], y[:, 2]], 1)
        return mean, y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], y[:, 9]


class _PlanInfo:
    """What forward_frames needs of a plan, computed once: each word's height in the tree, its module."""

    __slots__ = ("heights", "children", "modules")

    def __init__(self, plan: Plan, compositional: bool, modules: list):
        self.modules = modules  #: each word's module
        self.children = plan.children if compositional else tuple(() for _ in plan.keys)
        heights: list[int] = []
        for kids in self.children:
            heights.append(0 if not kids else 1 + max(heights[k] for k in kids))
        self.heights = heights


def _gru(cell: nn.GRUCell, x: Tensor, h: Tensor | None) -> Tensor:
    """cell(x, h) without the module call's overhead (one tree node costs a few dozen such calls)."""
    if h is None:
        h = x.new_zeros(x.shape[0], cell.hidden_size)
    return torch.gru_cell(x, h, cell.weight_ih, cell.weight_hh, cell.bias_ih, cell.bias_hh)


def _gather(scene_features: Tensor, rows, idx: List[int]) -> Tensor:
    """scene_features[idx]; from `rows` (scene_features unbound, when the caller keeps them: many
    calls on one batch's features) so that the backward pass touches only the rows used, not a
    zero-filled copy of all of them per call."""
    if rows is None:
        return scene_features.index_select(0, torch.tensor(idx))
    return torch.stack([rows[u] for u in idx])


def _stack_cells(cells: List[nn.GRUCell]) -> tuple:
    """The GRU weights of a plan's words, stacked (for `_stacked_gru`, at inference)."""
    return (torch.stack([c.weight_ih for c in cells]), torch.stack([c.weight_hh for c in cells]),
            torch.stack([c.bias_ih for c in cells])[:, :, None], torch.stack([c.bias_hh for c in cells])[:, :, None])


def _stacked_gru(stacked: tuple, x: Tensor, h: Tensor | None) -> Tensor:
    """Every word's GRU cell of one node at once: x (w, C_F), h (w, H) or None -> (w, H)."""
    w_ih, w_hh, b_ih, b_hh = stacked
    gi = torch.baddbmm(b_ih, w_ih, x[:, :, None]).squeeze(2)
    gh = (b_hh if h is None else torch.baddbmm(b_hh, w_hh, h[:, :, None])).squeeze(2)
    hid = gi.shape[1] // 3
    r, z = torch.sigmoid(gi[:, :2 * hid] + gh[:, :2 * hid]).chunk(2, 1)
    n = torch.tanh(gi[:, 2 * hid:] + r * gh[:, 2 * hid:])
    return (1.0 - z) * n if h is None else n + z * (h - n)


class FrameOutputs:
    """forward_frames' result, batched: the proposal of every frame (mean, log_std, grip_logits,
    stop_logit: (N, ...)), every word's new hidden state, and the maps. `output(i)` is frame i's
    Output; `root_logmaps()` the roots' log-maps (N, G*G)."""

    def __init__(self, mean, log_std, grip_logits, stop_logit, hidden, node_offsets, words, logmaps, node_map):
        self.mean, self.log_std, self.grip_logits, self.stop_logit = mean, log_std, grip_logits, stop_logit
        self.hidden = hidden  #: (nodes, H): frame i's words at node_offsets[i] ...
        self.node_offsets, self.words = node_offsets, words
        self.logmaps = logmaps  #: (context nodes, G*G)
        self.node_map = node_map  #: frame node -> its context node's row in logmaps

    def __len__(self) -> int:
        return len(self.words)

    def frame_hidden(self, i: int) -> Tensor:
        o = self.node_offsets[i]
        return self.hidden[o:o + self.words[i]]

    def root_logmaps(self) -> Tensor:
        roots = [o + w - 1 for o, w in zip(self.node_offsets, self.words)]
        return self.logmaps[self.node_map[roots]]

    def output(self, i: int) -> Output:
        o, w = self.node_offsets[i], self.words[i]
        maps = self.logmaps[self.node_map[o:o + w]].exp()
        return Output(self.mean[i:i + 1], self.log_std[i:i + 1], self.grip_logits[i:i + 1], self.stop_logit[i:i + 1],
                      self.hidden[o:o + w, None], [m[None] for m in maps.unbind(0)])

    def __iter__(self):
        return (self.output(i) for i in range(len(self)))

    __getitem__ = output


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
        self._plans: dict = {}

    def initial_hidden(self, plan: Plan, batch: int) -> Tensor:
        return torch.zeros(plan.words, batch, HIDDEN)

    def _module(self, key: str) -> nn.Module:
        return self.words[key.replace("/", "_")] if self.arch == "compositional" else self.words[key.split("/")[0]]

    def _info(self, plan: Plan) -> _PlanInfo:
        info = self._plans.get(plan)
        if info is None:
            info = self._plans[plan] = _PlanInfo(plan, self.arch == "compositional", [self._module(k) for k in plan.keys])
        return info

    def _forward_one(self, plan: Plan, scene_features: Tensor, scene_centres: Tensor, scene: int, pose: Tensor,
                     proprio: Tensor, hidden: Tensor | None, projections: dict | None) -> FrameOutputs:
        """forward_frames on one frame (what a tree node costs): the same computation with none
        of the batch's bookkeeping."""
        info = self._info(plan)
        rows = None if projections is None else projections.get("rows")
        feats = scene_features[scene] if rows is None else rows[scene]
        c, g, _ = feats.shape
        logmaps: list[Tensor] = []
        probs: list[Tensor] = []
        for j, key in enumerate(plan.keys):
            module = info.modules[j]
            kids = info.children[j]
            h = None if hidden is None else hidden[j:j + 1]
            if projections is None:
                lm = module.attend(module.project(feats[None]), [logmaps[k] for k in kids], h)
            else:
                cached = projections.setdefault((key, "folded"), {})
                folded = cached.get(scene)
                if folded is None:
                    window = projections.get("windows", {}).get(scene)
                    if window is not None and window[0] in cached:  # from the parent arrangement's, in the window
                        folded = cached[scene] = module.fold_window(cached[window[0]], feats, window[1:])
                    else:
                        folded = cached[scene] = module.fold(module.project(feats[None])[0])
                lm = module.attend_one(folded, [probs[k] for k in kids], [logmaps[k] for k in kids], h)
            logmaps.append(lm)
            probs.append(lm.exp())
        maps = torch.cat(logmaps)
        w = len(logmaps)
        a = torch.cat(probs)
        x0, y0, th = pose[0].tolist()
        cs, sn = math.cos(th), math.sin(th)
        # The maps' centroids in the robot's frame: (world - robot position) rotated by -heading.
        rel = (a @ CELL_OFFSETS + (scene_centres[scene] - pose[0, :2])) @ torch.tensor([[cs, -sn], [sn, cs]])
        x = torch.cat([a @ feats.view(c, g * g).T, rel / COORD_SCALE, proprio.expand(w, 2)], 1)
        if projections is None:
            new_h = torch.cat([_gru(info.modules[j].cell, x[j:j + 1], None if hidden is None else hidden[j:j + 1])
                               for j in range(w)])
        else:
            stacked = projections.get(("gru", plan))
            if stacked is None:
                stacked = projections[("gru", plan)] = _stack_cells([m.cell for m in info.modules])
            new_h = _stacked_gru(stacked, x, hidden)
        index = torch.arange(w)
        if self.arch == "compositional":
            mean, log_std, grip, stop = self.head(new_h[-1:], rel[-1:], proprio)
            return FrameOutputs(mean, log_std, grip, stop, new_h, [0], [w], maps, index)
        parts = [self.heads[key.split("/")[0]](new_h[j:j + 1], rel[j:j + 1], proprio) for j, key in enumerate(plan.keys)]
        mean, log_std, grip, stop = (torch.cat(t) for t in zip(*parts))
        prec = torch.exp(-2.0 * log_std)
        tot = prec.sum(0, keepdim=True)
        return FrameOutputs((prec * mean).sum(0, keepdim=True) / tot, -0.5 * torch.log(tot), grip.sum(0, keepdim=True),
                            stop.sum(0, keepdim=True), new_h, [0], [w], maps, index)

    def forward_frames(self, plans: Sequence[Plan], scene_features: Tensor, scene_centres: Tensor,
                       feature_index: Tensor, pose: Tensor, proprio: Tensor, hidden: List[Tensor] | None,
                       projections: dict | None = None, roots_only: bool = False) -> FrameOutputs:
        """plans[i] on frame i: scene features (S, C, G, G) and their views' centres (S, 2) picked
        by feature_index (N,), the robot's pose (N, 3) and proprioception (N, 2), hidden[i]
        (words_i, H), or None for every hidden state zero. `projections`, at inference, caches
        each (word, arrangement)'s scene projection across calls. `roots_only` (compositional):
        the output holds each frame's root alone (its hidden state and map), what a loss on the
        proposal needs; the other words' GRUs are not run.

        First the maps, level by level, once per *context*: a frame, or with hidden None a
        distinct (plan, arrangement), which all its frames share. Then, per frame, each word's GRU
        (one call per module) and the heads."""
        n, g2 = len(plans), scene_features.shape[-1] * scene_features.shape[-2]
        rows = None if projections is None else projections.get("rows")
        if n == 1 and not roots_only:
            return self._forward_one(plans[0], scene_features, scene_centres, int(feature_index[0]), pose, proprio,
                                     None if hidden is None else hidden[0], projections)
        fi = feature_index.tolist()
        if hidden is None:
            ids: dict = {}
            ctx_of = [ids.setdefault((p, s), len(ids)) for p, s in zip(plans, fi)]
            contexts = list(ids)
        else:
            ctx_of, contexts = list(range(n)), list(zip(plans, fi))
        infos = [self._info(p) for p, _ in contexts]
        ctx_offsets = np.cumsum([0] + [p.words for p, _ in contexts]).tolist()
        h_all = torch.cat(hidden) if hidden is not None else None  # frame nodes = context nodes here
        # The maps, level by level; each (word, arity) module once per level on all its nodes.
        groups: dict[tuple[int, str], list[int]] = {}
        node_scene: list[int] = []
        for c, ((p, s), info) in enumerate(zip(contexts, infos)):
            for j, key in enumerate(p.keys):
                groups.setdefault((info.heights[j], key), []).append(ctx_offsets[c] + j)
                node_scene.append(s)
        node_ctx = np.repeat(np.arange(len(contexts)), [p.words for p, _ in contexts]).tolist()
        maps: List[Tensor | None] = [None] * ctx_offsets[-1]
        order = sorted(groups.items(), key=lambda kv: kv[0][0])
        uniqs, wheres = [], []
        for _, ks in order:
            scenes: dict[int, int] = {}
            wheres.append([scenes.setdefault(node_scene[k], len(scenes)) for k in ks])
            uniqs.append(list(scenes))
        if projections is None:  # every group's arrangements gathered at once, then split (cheap to differentiate)
            chunks = _gather(scene_features, None, [u for us in uniqs for u in us]).split(
                [len(us) for us in uniqs])
        for gi, ((lv, key), ks) in enumerate(order):
            module = self._module(key)
            uniq, where = uniqs[gi], wheres[gi]
            if projections is None:
                projected = module.project(chunks[gi])
            else:
                cached = projections.setdefault(key, {})
                missing = [u for u in uniq if u not in cached]
                if missing:
                    fresh = module.project(_gather(scene_features, rows, missing))
                    for u, f_ in zip(missing, fresh.unbind(0)):
                        cached[u] = f_
                projected = torch.stack([cached[u] for u in uniq])
            if len(uniq) == 1:
                projected = projected.expand(len(ks), -1, -1)
            elif len(uniq) < len(ks):  # some nodes share an arrangement (otherwise `where` is the identity)
                projected = projected.index_select(0, torch.tensor(where))
            info_kids = [infos[node_ctx[k]].children[k - ctx_offsets[node_ctx[k]]] for k in ks]
            child = [torch.stack([maps[ctx_offsets[node_ctx[k]] + kids[i]] for k, kids in zip(ks, info_kids)])
                     for i in range(module.arity)]
            h = None if h_all is None else h_all.index_select(0, torch.tensor(ks))
            for k, m in zip(ks, module.attend(projected, child, h).unbind(0)):
                maps[k] = m
        logmaps = torch.stack(maps)
        a = logmaps.exp()
        ns = torch.tensor(node_scene)
        # What each context node's map pools: the scene features under it (one product per
        # arrangement, not a gathered copy of its features per node), and where it lies.
        by_scene: dict[int, list[int]] = {}
        for k, u in enumerate(node_scene):
            by_scene.setdefault(u, []).append(k)
        c_s = scene_features.shape[1]
        if len(by_scene) == 1:
            one = scene_features[node_scene[0]] if rows is None else rows[node_scene[0]]
            pooled_ctx = a @ one.reshape(c_s, g2).T
        else:  # one batched product: each arrangement's maps padded to the most any has
            width = max(len(ks) for ks in by_scene.values())
            pad = np.full((len(by_scene), width), len(node_scene))  # the index of an appended zero map
            slot = np.empty(len(node_scene), dtype=np.int64)
            for r, ks in enumerate(by_scene.values()):
                pad[r, :len(ks)] = ks
                slot[ks] = r * width + np.arange(len(ks))
            a_pad = torch.cat([a, a.new_zeros(1, g2)]).index_select(0, torch.from_numpy(pad.ravel()))
            sf_used = _gather(scene_features, rows, list(by_scene)).flatten(2)
            pooled = torch.bmm(a_pad.view(len(by_scene), width, g2), sf_used.transpose(1, 2))
            pooled_ctx = pooled.reshape(-1, c_s).index_select(0, torch.from_numpy(slot))
        centroid_ctx = a @ CELL_OFFSETS + scene_centres.index_select(0, ns)
        # Per frame node (with roots_only, the roots alone: the other words' new hidden states
        # would be computed for nothing when the frame's hidden states are not carried on).
        roots_only = roots_only and self.arch == "compositional"
        words = [1 if roots_only else p.words for p in plans]
        node_offsets = np.cumsum([0] + words).tolist()
        frame_of = np.repeat(np.arange(n), words)
        first = [p.words - 1 if roots_only else 0 for p in plans]
        node_map = torch.from_numpy(np.concatenate([ctx_offsets[ctx_of[i]] + f + np.arange(w)
                                                    for i, (w, f) in enumerate(zip(words, first))]))
        frame_t = torch.from_numpy(frame_of)
        rel = robot_frame(centroid_ctx.index_select(0, node_map), pose.index_select(0, frame_t))
        prop = proprio.index_select(0, frame_t)
        x = torch.cat([pooled_ctx.index_select(0, node_map), rel / COORD_SCALE, prop], 1)
        h_prev = h_all if h_all is not None else torch.zeros(len(frame_of), HIDDEN)
        by_key: dict[str, list[int]] = {}
        k = 0
        for p in plans:
            for key in (p.keys[-1:] if roots_only else p.keys):
                by_key.setdefault(key, []).append(k)
                k += 1
        if len(by_key) == 1:
            new_h = self._module(next(iter(by_key))).cell(x, h_prev)
        else:
            parts, order = [], []
            for key, ks in by_key.items():
                idx = torch.tensor(ks)
                parts.append(_gru(self._module(key).cell, x.index_select(0, idx),
                                  h_prev.index_select(0, idx) if hidden is not None else None))
                order.extend(ks)
            new_h = torch.cat(parts).index_select(0, torch.argsort(torch.tensor(order)))
        if self.arch == "compositional":
            roots = torch.tensor([o + w - 1 for o, w in zip(node_offsets, words)])
            mean, log_std, grip, stop = self.head(new_h[roots], rel[roots], proprio)
            return FrameOutputs(mean, log_std, grip, stop, new_h, node_offsets, words, logmaps, node_map)
        # BoW: each word's own head, combined as a product of experts per frame.
        order = []
        by_word: dict[str, list[int]] = {}
        k = 0
        for p in plans:
            for key in p.keys:
                by_word.setdefault(key.split("/")[0], []).append(k)
                k += 1
        chunks = []
        for word, ks in by_word.items():
            idx = torch.tensor(ks)
            chunks.append(self.heads[word](new_h[idx], rel[idx], prop[idx]))
            order.extend(ks)
        inv = torch.argsort(torch.tensor(order))
        res = [torch.cat([c[j] for c in chunks])[inv] for j in range(4)]
        prec = torch.exp(-2.0 * res[1])
        tot = torch.zeros(n, 3).index_add(0, frame_t, prec)
        mean = torch.zeros(n, 3).index_add(0, frame_t, prec * res[0]) / tot
        grip = torch.zeros(n, 3).index_add(0, frame_t, res[2])
        stop = torch.zeros(n).index_add(0, frame_t, res[3])
        return FrameOutputs(mean, -0.5 * torch.log(tot), grip, stop, new_h, node_offsets, words, logmaps, node_map)


def proprio_of(state) -> list[float]:
    return [state.opening / _MAX_OPENING, 0.0 if state.holding_index is None else 1.0]


__all__ = ["C_F", "CentroidHead", "GRID", "SCENE_PPM", "SCENE_SIZE", "SceneCache", "SceneCNN", "SceneNet", "SoftWord",
           "FrameOutputs", "cell_world", "proprio_of", "robot_frame"]


#: Output cells of SceneCNN each view pixel reaches: cell i reads pixel rows 8i-12 .. 8i+15 (a
#: 4-px patch, then two 3x3 convolutions, the first of stride 2), so a change to pixel rows y0..y1
#: changes cells ceil((y0-15)/8) .. floor((y1+12)/8).
_CELL_PX, _REACH_BEFORE, _REACH_AFTER = 8, 15, 12
#: Cells of halo around a recomputed window: its crop's own padding reaches two cells in.
_HALO = 2


def changed_window(before: np.ndarray, after: np.ndarray, grid: int = GRID):
    """The cells (i0, i1, j0, j1), inclusive, whose features can differ between two scene views,
    or None if the views are equal. The C++ guide computes the same (cpp/torchscript/torch_guide.cpp)."""
    ne = before != after
    rows = np.flatnonzero(ne.reshape(ne.shape[0], -1).any(1))
    if len(rows) == 0:
        return None
    cols = np.flatnonzero(ne[rows[0]:rows[-1] + 1].any(0).any(1))

    def span(lo, hi):
        return max(0, -((_REACH_BEFORE - lo) // _CELL_PX)), min(grid - 1, (hi + _REACH_AFTER) // _CELL_PX)

    (i0, i1), (j0, j1) = span(int(rows[0]), int(rows[-1])), span(int(cols[0]), int(cols[-1]))
    return i0, i1, j0, j1


def paste(full: Tensor, part: Tensor, window, grid: int = GRID) -> Tensor:
    """A copy of `full` (..., G*G) whose window of cells is `part` (..., h*w)."""
    i0, i1, j0, j1 = window
    out = full.clone()
    out.view(-1, grid, grid)[:, i0:i1 + 1, j0:j1 + 1] = part.reshape(-1, i1 - i0 + 1, j1 - j0 + 1)
    return out


class SceneCache:
    """Scene features per arrangement for one map, computed when first seen: tree nodes that move
    nothing share their parent's. A node that moves something (a push, what the robot carries) has
    its features computed from its parent's: the CNN runs only on the window of cells the change
    can reach (a crop of the view with a halo), pasted into the parent's features, and each word's
    projection likewise (`windows`). Equal views share one row."""

    def __init__(self, net: SceneNet, world: _core.World):
        self.net, self.world = net, world
        self.centre = torch.tensor([world.scene_centre(SCENE_SIZE, SCENE_PPM)], dtype=torch.float32)
        self.index: dict[bytes, int] = {}  # arrangement (State.scene_key) -> row of the features
        self.states: list = []  # per row, a state showing it (to render it again)
        self.windows: dict[int, tuple] = {}  # row -> (parent row, i0, i1, j0, j1): what differs from the parent
        self._rows: list[Tensor] = []  # the features, one (C, G, G) per row
        #: (word, arrangement) -> the word's scene projection; the rows and windows for forward_frames
        self.projections: dict = {"windows": self.windows, "rows": self._rows}

    def _view(self, state) -> np.ndarray:
        return self.world.observe_scene(state, SCENE_SIZE, SCENE_PPM)

    @torch.no_grad()
    def lookup(self, states, parents=None) -> Tensor:
        """Rows of `features()` for each state; `parents[i]`, the row of the state's tree parent
        (or None), lets a new arrangement be computed from its parent's."""
        rows = []
        for i, s in enumerate(states):
            key = s.scene_key()
            row = self.index.get(key)
            if row is None:
                parent = None if parents is None else parents[i]
                row = self.index[key] = self._compute(s, parent)
            rows.append(row)
        return torch.tensor(rows)

    def _compute(self, state, parent: int | None) -> int:
        image = self._view(state)
        window = None
        if parent is not None:
            window = changed_window(self._view(self.states[parent]), image)
            if window is None:
                return parent  # the same view: the same features
            i0, i1, j0, j1 = window
            if (i1 - i0 + 1) * (j1 - j0 + 1) > GRID * GRID // 4:
                window = None  # most of the view: the whole CNN is as cheap
        if window is None:
            feats = self.net.cnn(torch.from_numpy(image[None]))[0].contiguous()
        else:
            i0, i1, j0, j1 = window
            a0, a1, b0, b1 = max(0, i0 - _HALO), min(GRID - 1, i1 + _HALO), max(0, j0 - _HALO), min(GRID - 1, j1 + _HALO)
            crop = np.ascontiguousarray(image[_CELL_PX * a0:_CELL_PX * (a1 + 1), _CELL_PX * b0:_CELL_PX * (b1 + 1)])
            part = self.net.cnn(torch.from_numpy(crop[None]))[0, :, i0 - a0:i1 - a0 + 1, j0 - b0:j1 - b0 + 1]
            feats = paste(self._rows[parent].view(C_SCENE, -1), part, window).view(C_SCENE, GRID, GRID)
        self._rows.append(feats)
        self.states.append(state)
        row = len(self._rows) - 1
        if window is not None:
            self.windows[row] = (parent,) + window
        return row

    def features(self) -> Tensor:
        return torch.stack(self._rows)

    @torch.no_grad()
    def step(self, plans, states, hidden, parents=None) -> "FrameOutputs":
        """The network on (plan, state, hidden) triples; `parents` as in lookup."""
        idx = self.lookup(states, parents)
        pose = torch.tensor([s.robot_pose for s in states], dtype=torch.float32)
        prop = torch.tensor([proprio_of(s) for s in states], dtype=torch.float32)
        # The rows are read through projections["rows"]; one node needs no stacked copy of them all.
        feats = self._rows[0][None] if len(states) == 1 else torch.stack(self._rows)
        outs = self.net.forward_frames(plans, feats, self.centre.expand(len(self._rows), 2), idx, pose, prop, hidden,
                                       self.projections)
        outs.scene_rows = idx.tolist()  #: each frame's row (a node's children compute theirs from it)
        return outs
