"""The scene networks: the compositional network (arch 'compositional') and BoW (arch 'bow').

Batched across trees. `SceneNet.forward_frames` evaluates any number of (plan, features, hidden)
frames at once: each (word, arity) module runs once per tree level on all its occurrences in the
batch, so a batch of mixed commands costs a few dozen module calls, not one per word per tree.
With every hidden state zero (training's frames stage) a map depends only on the command and the
arrangement, so the maps are computed once per distinct pair, whatever the frames' robot poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Sequence

import numpy as np
import torch
from torch import Tensor, nn

from .basics import WORD_ARITIES, Plan, module_key
from .cnn import CNNS, FEATURE_NORMS, FoveaCNN
from .head import CentroidHead
from .view import C_FOVEA, CELL_OFFSETS, COORD_SCALE, HIDDEN, robot_frame
from .word import RELATIONS, RelationWord, SoftWord


@dataclass
class Output:
    """One frame's network output."""

    mean: Tensor  #: (B, 3) normalised move mean
    log_std: Tensor  #: (B, 3)
    grip_logits: Tensor  #: (B, 3)
    stop_logit: Tensor  #: (B,)
    hidden: Tensor  #: (words, B, H)
    attention: List[Tensor]  #: per word (B, G*G), in post-order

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


#: Which words read the scene features themselves: "all" (every word: F itself beside F under each
#: child's map) or "leaves" (the paper's: a word with children sees the scene only through its
#: children's maps).
WORD_SCENE = ("all", "leaves")
#: The shipped scene CNN (models.cnn.CNNS), what a network gets unless told otherwise and what a
#: checkpoint from before the choice existed holds.
DEFAULT_CNN = "patch"
#: The architectures: the compositional network, and the bag of words (DESIGN §6).
ARCHITECTURES = ("compositional", "bow")


class SceneNet(nn.Module):
    """The compositional network (arch 'compositional') or BoW (arch 'bow') on the scene view."""

    view = "scene"
    ceiling = False  #: whether the words' maps are the referent masks (models.ceiling: diagnostic only)
    #: whether the scene features are each cell's exact attributes (models.features_ceiling: diagnostic only)
    exact_features = False
    one_frame_path = True  #: whether one frame takes _forward_one (a tree node's cost), not the batched path

    def __init__(self, arch: str = "compositional", word_scene: str = "all", cnn: str = DEFAULT_CNN, fovea: bool = False,
                 readout: str = "centroid", feature_norm: str = "none", relation: str = "none", stop: str = "linear"):
        super().__init__()
        if word_scene not in WORD_SCENE:
            raise ValueError(f"word scene: expected one of {', '.join(WORD_SCENE)}, not {word_scene!r}")
        if cnn not in CNNS:
            raise ValueError(f"cnn: expected one of {', '.join(CNNS)}, not {cnn!r}")
        self.arch, self.word_scene, self.cnn_name = arch, word_scene, cnn
        self.readout = readout  #: what the heads read of their map (head.HEADS)
        self.stop = stop  #: how the heads read the stop (head.STOPS)
        if feature_norm not in FEATURE_NORMS:
            raise ValueError(f"feature norm: expected one of {', '.join(FEATURE_NORMS)}, not {feature_norm!r}")
        self.feature_norm = feature_norm  #: how the CNN's features are normalised for the words (cnn.FEATURE_NORMS)
        #: what a word with children reads of where its children attend (word.RELATIONS; BoW: none)
        self.relation = relation if arch == "compositional" else "none"
        self.cnn = CNNS[cnn]()
        self.cnn.feature_norm = feature_norm
        #: the fovea's own small CNN (None: no fovea); its features reach the proposal heads alone
        self.fovea = FoveaCNN() if fovea else None
        nf = C_FOVEA if fovea else 0
        if arch == "compositional":
            sees = word_scene == "all"
            if relation not in RELATIONS:
                raise ValueError(f"relation: expected one of {', '.join(RELATIONS)}, not {relation!r}")

            def word(a: int) -> SoftWord:
                return RelationWord(a, sees, relation) if a > 0 and relation != "none" else SoftWord(a, sees)
            self.words = nn.ModuleDict({module_key(w, a).replace("/", "_"): word(a) for w, a in WORD_ARITIES})
            self.head = CentroidHead(nf, readout, stop)
        elif arch == "bow":
            words = sorted({w for w, _ in WORD_ARITIES})
            self.words = nn.ModuleDict({w: SoftWord(0) for w in words})
            self.heads = nn.ModuleDict({w: CentroidHead(nf, readout, stop) for w in words})
        else:
            raise ValueError(f"arch: unknown architecture {arch!r} (expected {', '.join(ARCHITECTURES)})")
        self._plans: dict = {}

    @property
    def uses_fovea(self) -> bool:
        return self.fovea is not None

    def fovea_features(self, images: Tensor) -> Tensor:
        """Fovea images (N, 64, 64, 3) uint8 -> (N, C_FOVEA); callers render them only where
        `uses_fovea`."""
        if self.fovea is None:
            raise ValueError("fovea: this network has no fovea")
        return self.fovea(images)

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
                     proprio: Tensor, hidden: Tensor | None, projections: dict | None,
                     fovea: Tensor | None = None) -> FrameOutputs:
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
        rot = torch.tensor([[cs, -sn], [sn, cs]])
        rel = (a @ CELL_OFFSETS + (scene_centres[scene] - pose[0, :2])) @ rot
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

        def peak(head: nn.Module, j: int) -> Tensor | None:  # the peak of word j's map, in the robot's frame
            if not head.reads_peak:
                return None
            return (head.peak(logmaps[j], CELL_OFFSETS) + (scene_centres[scene] - pose[0, :2])) @ rot
        if self.arch == "compositional":
            mean, log_std, grip, stop = self.head(new_h[-1:], rel[-1:], proprio, fovea, peak(self.head, w - 1))
            return FrameOutputs(mean, log_std, grip, stop, new_h, [0], [w], maps, index)
        heads = [self.heads[key.split("/")[0]] for key in plan.keys]
        parts = [head(new_h[j:j + 1], rel[j:j + 1], proprio, fovea, peak(head, j)) for j, head in enumerate(heads)]
        words_mean, words_log_std, words_grip, words_stop = (torch.cat(t) for t in zip(*parts))
        mean, log_std, grip, stop = product_of_experts(words_mean, words_log_std, words_grip, words_stop)
        return FrameOutputs(mean, log_std, grip, stop, new_h, [0], [w], maps, index)

    def forward_frames(self, plans: Sequence[Plan], scene_features: Tensor, scene_centres: Tensor,
                       feature_index: Tensor, pose: Tensor, proprio: Tensor, hidden: List[Tensor] | None,
                       projections: dict | None = None, roots_only: bool = False,
                       fovea: Tensor | None = None) -> FrameOutputs:
        """plans[i] on frame i: scene features (S, C, G, G) and their views' centres (S, 2) picked
        by feature_index (N,), the robot's pose (N, 3) and proprioception (N, 2), the fovea's
        features (N, C_FOVEA) where the network has one (`fovea_features`), hidden[i]
        (words_i, H), or None for every hidden state zero. `projections`, at inference, caches
        each (word, arrangement)'s scene projection across calls. `roots_only` (compositional):
        the output holds each frame's root alone (its hidden state and map), what a loss on the
        proposal needs; the other words' GRUs are not run.

        First the maps, level by level, once per *context*: a frame, or with hidden None a
        distinct (plan, arrangement), which all its frames share. Then, per frame, each word's GRU
        (one call per module) and the heads."""
        n = len(plans)
        rows = None if projections is None else projections.get("rows")
        if n == 1 and not roots_only and self.one_frame_path:
            return self._forward_one(plans[0], scene_features, scene_centres, int(feature_index[0]), pose, proprio,
                                     None if hidden is None else hidden[0], projections, fovea)
        ctx = _Contexts(self, plans, feature_index.tolist(), hidden)
        h_all = torch.cat(hidden) if hidden is not None else None  # frame nodes = context nodes here
        logmaps = self._context_maps(ctx, scene_features, rows, projections, h_all)
        a = logmaps.exp()
        pooled_ctx = _pool_under_maps(a, ctx.node_scene, scene_features, rows)
        centroid_ctx = a @ CELL_OFFSETS + scene_centres.index_select(0, torch.tensor(ctx.node_scene))
        # Per frame node (with roots_only, the roots alone: the other words' new hidden states
        # would be computed for nothing when the frame's hidden states are not carried on).
        roots_only = roots_only and self.arch == "compositional"
        words = [1 if roots_only else p.words for p in plans]
        node_offsets = np.cumsum([0] + words).tolist()
        frame_t = torch.from_numpy(np.repeat(np.arange(n), words))
        first = [p.words - 1 if roots_only else 0 for p in plans]
        node_map = torch.from_numpy(np.concatenate([ctx.offsets[ctx.of_frame[i]] + f + np.arange(w)
                                                    for i, (w, f) in enumerate(zip(words, first))]))
        rel = robot_frame(centroid_ctx.index_select(0, node_map), pose.index_select(0, frame_t))
        prop = proprio.index_select(0, frame_t)
        x = torch.cat([pooled_ctx.index_select(0, node_map), rel / COORD_SCALE, prop], 1)
        h_prev = h_all if h_all is not None else torch.zeros(len(frame_t), HIDDEN)
        keys = [key for p in plans for key in (p.keys[-1:] if roots_only else p.keys)]
        new_h = self._frame_grus(keys, x, h_prev, hidden is not None)
        def centres_and_poses() -> tuple[Tensor, Tensor]:  # each frame node's view centre and robot pose (peak heads)
            return (scene_centres.index_select(0, torch.tensor(ctx.node_scene)).index_select(0, node_map),
                    pose.index_select(0, frame_t))
        if self.arch == "compositional":
            roots = torch.tensor([o + w - 1 for o, w in zip(node_offsets, words)])
            peak = None
            if self.head.reads_peak:  # the roots' map peaks, in the robot's frame
                centres, poses = centres_and_poses()
                peak = robot_frame(self.head.peak(logmaps[node_map[roots]], CELL_OFFSETS) + centres[roots], poses[roots])
            mean, log_std, grip, stop = self.head(new_h[roots], rel[roots], proprio, fovea, peak)
            return FrameOutputs(mean, log_std, grip, stop, new_h, node_offsets, words, logmaps, node_map)
        fov = None if fovea is None else fovea.index_select(0, frame_t)
        where = (logmaps.index_select(0, node_map), *centres_and_poses()) if self.readout == "peak" else None
        words_mean, words_log_std, words_grip, words_stop = self._bow_heads(keys, new_h, rel, prop, fov, where)
        mean, log_std, grip, stop = product_of_experts(words_mean, words_log_std, words_grip, words_stop, frame_t, n)
        return FrameOutputs(mean, log_std, grip, stop, new_h, node_offsets, words, logmaps, node_map)

    def _context_maps(self, ctx: "_Contexts", scene_features: Tensor, rows, projections: dict | None,
                      h_all: Tensor | None) -> Tensor:
        """Every context node's log-map (nodes, G*G), level by level: each (word, arity) module once
        per level on all its nodes, on the arrangements they stand in."""
        groups: dict[tuple[int, str], list[int]] = {}
        for c, ((p, _), info) in enumerate(zip(ctx.contexts, ctx.infos)):
            for j, key in enumerate(p.keys):
                groups.setdefault((info.heights[j], key), []).append(ctx.offsets[c] + j)
        maps: List[Tensor | None] = [None] * ctx.offsets[-1]
        order = sorted(groups.items(), key=lambda kv: kv[0][0])
        uniqs, wheres = [], []
        for _, ks in order:
            scenes: dict[int, int] = {}
            wheres.append([scenes.setdefault(ctx.node_scene[k], len(scenes)) for k in ks])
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
            node_ctx = ctx.node_ctx
            info_kids = [ctx.infos[node_ctx[k]].children[k - ctx.offsets[node_ctx[k]]] for k in ks]
            child = [torch.stack([maps[ctx.offsets[node_ctx[k]] + kids[i]] for k, kids in zip(ks, info_kids)])
                     for i in range(module.arity)]
            h = None if h_all is None else h_all.index_select(0, torch.tensor(ks))
            for k, m in zip(ks, module.attend(projected, child, h).unbind(0)):
                maps[k] = m
        return torch.stack(maps)

    def _frame_grus(self, keys: List[str], x: Tensor, h_prev: Tensor, carried: bool) -> Tensor:
        """Each frame node's new hidden state, one GRU call per module on all its nodes (`keys`:
        each node's module key, in node order; `carried`: h_prev holds real hidden states)."""
        by_key: dict[str, list[int]] = {}
        for k, key in enumerate(keys):
            by_key.setdefault(key, []).append(k)
        if len(by_key) == 1:
            return self._module(next(iter(by_key))).cell(x, h_prev)
        parts, order = [], []
        for key, ks in by_key.items():
            idx = torch.tensor(ks)
            parts.append(_gru(self._module(key).cell, x.index_select(0, idx),
                              h_prev.index_select(0, idx) if carried else None))
            order.extend(ks)
        return torch.cat(parts).index_select(0, torch.argsort(torch.tensor(order)))

    def _bow_heads(self, keys: List[str], new_h: Tensor, rel: Tensor, prop: Tensor,
                   fov: Tensor | None, where: tuple | None = None) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """BoW: each node's word's own head (one call per word on all its nodes), back in node
        order: [mean, log_std, grip_logits, stop_logit]. `where` (peak heads): each node's
        log-map, its view's centre and its robot pose, of which each head takes its map's peak."""
        by_word: dict[str, list[int]] = {}
        for k, key in enumerate(keys):
            by_word.setdefault(key.split("/")[0], []).append(k)
        chunks, order = [], []
        for word, ks in by_word.items():
            idx = torch.tensor(ks)
            head = self.heads[word]
            peak = None
            if where is not None:
                lm, centre, pose = (t[idx] for t in where)
                peak = robot_frame(head.peak(lm, CELL_OFFSETS) + centre, pose)
            chunks.append(head(new_h[idx], rel[idx], prop[idx], None if fov is None else fov[idx], peak))
            order.extend(ks)
        inv = torch.argsort(torch.tensor(order))
        mean, log_std, grip, stop = (torch.cat([c[j] for c in chunks])[inv] for j in range(4))
        return mean, log_std, grip, stop


def product_of_experts(mean: Tensor, log_std: Tensor, grip: Tensor, stop: Tensor, frame: Tensor | None = None,
                       frames: int = 1) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """BoW's combination of its words' heads into one proposal per frame: the Gaussians' product
    (precision-weighted mean, summed precision), the gripper logits and stop logits summed. Rows
    are words; `frame` (rows,) says whose frame each is, None: all one frame. (The C++ guide's
    one, torch_guide.cpp, is the same arithmetic.)"""
    if frame is None:
        def total(t: Tensor) -> Tensor:
            return t.sum(0, keepdim=True)
    else:
        def total(t: Tensor) -> Tensor:
            return t.new_zeros((frames,) + tuple(t.shape[1:])).index_add(0, frame, t)
    prec = torch.exp(-2.0 * log_std)
    tot = total(prec)
    return total(prec * mean) / tot, -0.5 * torch.log(tot), total(grip), total(stop)


class _Contexts:
    """The contexts of a batch of frames: with hidden None each distinct (plan, arrangement) once
    (its frames share its maps), otherwise each frame; their nodes laid end to end."""

    def __init__(self, net: SceneNet, plans: Sequence[Plan], fi: List[int], hidden):
        if hidden is None:
            ids: dict = {}
            self.of_frame = [ids.setdefault((p, s), len(ids)) for p, s in zip(plans, fi)]
            self.contexts = list(ids)
        else:
            self.of_frame, self.contexts = list(range(len(plans))), list(zip(plans, fi))
        self.infos = [net._info(p) for p, _ in self.contexts]
        self.offsets = np.cumsum([0] + [p.words for p, _ in self.contexts]).tolist()
        #: each context node's arrangement and context
        self.node_scene = [s for p, s in self.contexts for _ in p.keys]
        self.node_ctx = np.repeat(np.arange(len(self.contexts)), [p.words for p, _ in self.contexts]).tolist()


def _pool_under_maps(a: Tensor, node_scene: List[int], scene_features: Tensor, rows) -> Tensor:
    """What each context node's map `a` (nodes, G*G) pools: the scene features under it, one product
    per arrangement (not a gathered copy of its features per node)."""
    c_s, g2 = scene_features.shape[1], scene_features.shape[-1] * scene_features.shape[-2]
    by_scene: dict[int, list[int]] = {}
    for k, u in enumerate(node_scene):
        by_scene.setdefault(u, []).append(k)
    if len(by_scene) == 1:
        one = scene_features[node_scene[0]] if rows is None else rows[node_scene[0]]
        return a @ one.reshape(c_s, g2).T
    # One batched product: each arrangement's maps padded to the most any has.
    width = max(len(ks) for ks in by_scene.values())
    pad = np.full((len(by_scene), width), len(node_scene))  # the index of an appended zero map
    slot = np.empty(len(node_scene), dtype=np.int64)
    for r, ks in enumerate(by_scene.values()):
        pad[r, :len(ks)] = ks
        slot[ks] = r * width + np.arange(len(ks))
    a_pad = torch.cat([a, a.new_zeros(1, g2)]).index_select(0, torch.from_numpy(pad.ravel()))
    sf_used = _gather(scene_features, rows, list(by_scene)).flatten(2)
    pooled = torch.bmm(a_pad.view(len(by_scene), width, g2), sf_used.transpose(1, 2))
    return pooled.reshape(-1, c_s).index_select(0, torch.from_numpy(slot))
