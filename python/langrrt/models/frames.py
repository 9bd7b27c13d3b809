"""The network on demonstrations' frames, as training and the diagnostics both run it: the scene
features of a batch's arrangements (in bfloat16 where the CPU has it), and whole demonstrations
step by step with each word's hidden state carried."""

from __future__ import annotations

import torch

from .data import SceneDemo, render_scenes
from .network import SceneNet
from .view import GRID, fovea_images

_GRID = (GRID, GRID)


def bf16_supported() -> bool:
    """Whether this CPU runs bfloat16 convolutions natively (AVX512-BF16 or AMX): where it does
    not, bfloat16 is emulated and slower than float32."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


#: Training's CNN precisions: auto (bfloat16 where the CPU has it), bf16, fp32.
CNN_PRECISIONS = ("auto", "bf16", "fp32")


def cnn_bf16(precision: str) -> bool:
    """Whether training's CNN runs in bfloat16 at `precision` (one of CNN_PRECISIONS)."""
    if precision not in CNN_PRECISIONS:
        raise ValueError(f"cnn precision: expected auto, bf16 or fp32, not {precision!r}")
    return precision == "bf16" or (precision == "auto" and bf16_supported())


def demo_features(net: SceneNet, demos: list[SceneDemo], precision: str = "auto"):
    """For every frame of `demos` in order (demonstration by demonstration, t = 0..T): the scene
    features of their distinct arrangements, the views' centres, each frame's index into them,
    its robot pose and proprioception, and the fovea's features of every frame (None without a
    fovea). With bfloat16 (mixed precision: float32 weights, bfloat16
    convolutions; on AMX half the CNN's time, a third of a frames step) the features are cast
    back to float32: everything after the CNN, and inference, stays float32."""
    items, centres, index = [], [], []
    for d in demos:
        index.append(d.scene + len(items))
        items.extend((d.world, s) for s in d.scene_states)
        centres.extend([d.centre] * len(d.scene_states))
    if net.ceiling:  # its maps are the referent masks of what each row shows
        net.bind_rows(items)  # type: ignore[operator]  # CeilingNet's
    if net.exact_features:
        feats = _per_demo(net, demos, lambda d: net.features_of([(d.world, s) for s in d.scene_states]))  # type: ignore[operator]
    elif not any(True for _ in net.cnn.parameters()):  # a hand-set CNN (nothing learned: cnn.ColourDetectorCNN)
        feats = _per_demo(net, demos, lambda d: net.cnn(render_scenes([(d.world, s) for s in d.scene_states])))
    elif _frozen_windows(net):
        feats = _frozen_window_features(net, demos)
    else:
        feats = _features(net, render_scenes(items), precision)
    fovea = None
    if net.uses_fovea:
        fovea = net.fovea_features(torch.cat([fovea_images(d.world, d.states) for d in demos]))
    return (feats, torch.stack(centres), torch.cat(index), torch.cat([d.robot for d in demos]),
            torch.cat([d.proprio for d in demos]), fovea)


def _features(net: SceneNet, images: torch.Tensor, precision: str) -> torch.Tensor:
    if cnn_bf16(precision):
        with torch.autocast("cpu", dtype=torch.bfloat16):
            feats = net.cnn(images)
        feats = feats.float()
    else:
        feats = net.cnn(images)
    return feats


def _frozen_windows(net: SceneNet) -> bool:
    """A frozen CNN of "windows" geometry (a pretrained backbone, --backbone-lr-scale 0): its
    window features are constants of the demonstration, kept from the first epoch on."""
    return type(net.cnn).GEOMETRY["kind"] == "windows" and not any(p.requires_grad for p in net.cnn.parameters())


def _frozen_window_features(net: SceneNet, demos: list[SceneDemo]) -> torch.Tensor:
    """The frozen windows CNN's features of the demonstrations' arrangements: each demonstration's
    distinct windows through the window layers once per training (about 100 a demonstration, 12
    KB), then every batch only `mix_cells` over them, which is what `forward` computes."""
    cache = net.__dict__.setdefault("_frozen_window_cache", {})  # id(demo) -> (demo, cells, index)
    cells, index, offset = [], [], 0
    for d in demos:
        hit = cache.get(id(d))
        if hit is None or hit[0] is not d:
            with torch.no_grad():
                win, border, inverse = net.cnn.windows(render_scenes([(d.world, s) for s in d.scene_states]))
                hit = cache[id(d)] = (d, net.cnn.window_cells(win, border), inverse.view(len(d.scene_states), *_GRID))
        cells.append(hit[1])
        index.append(hit[2] + offset)
        offset += hit[1].shape[0]
    with torch.no_grad():
        return net.cnn.mix_cells(torch.cat(cells), torch.cat(index))


def _per_demo(net: SceneNet, demos: list[SceneDemo], features) -> torch.Tensor:
    """Features that nothing learns (the features ceiling's, a hand-set CNN's): constants of each
    demonstration, `features(demo)` computed once per training and kept."""
    cache = net.__dict__.setdefault("_constant_feature_cache", {})  # id(demo) -> (demo, features)
    parts = []
    for d in demos:
        hit = cache.get(id(d))
        if hit is None or hit[0] is not d:
            with torch.no_grad():
                hit = cache[id(d)] = (d, features(d))
        parts.append(hit[1])
    return torch.cat(parts)


def clause_plan(d: SceneDemo, t: int):
    return d.plans[min(int(d.clause[t]), len(d.plans) - 1)]


def recurrent_steps(net: SceneNet, demos: list[SceneDemo], precision: str = "auto"):
    """Whole demonstrations step by step, each word's hidden state carried (fresh when a clause
    starts), as the planner carries it along a branch: yields (frames, plans, outputs) per step."""
    frames_all = [(b, t) for b, d in enumerate(demos) for t in range(d.steps + 1)]
    feats, centres, index_all, pose_all, prop_all, fovea_all = demo_features(net, demos, precision)
    pos = {f: k for k, f in enumerate(frames_all)}
    hidden: dict[tuple[int, int], torch.Tensor] = {}
    # Each (word, arrangement)'s scene projection, once for all the steps; the features as rows.
    projections: dict = {"rows": feats.unbind(0)}
    for t in range(max(d.steps for d in demos) + 1):
        frames = [(b, t) for b, d in enumerate(demos) if t <= d.steps]
        ks = torch.tensor([pos[f] for f in frames])
        plans = [clause_plan(demos[b], t) for b, _ in frames]
        hs = [hidden.get((b, int(demos[b].clause[t])), torch.zeros(p.words, 64)) for (b, _), p in zip(frames, plans)]
        outs = net.forward_frames(plans, feats, centres, index_all[ks], pose_all[ks], prop_all[ks], hs, projections,
                                  fovea=None if fovea_all is None else fovea_all[ks])
        for i, (b, _) in enumerate(frames):
            hidden[(b, int(demos[b].clause[t]))] = outs.frame_hidden(i)
        yield frames, plans, outs
