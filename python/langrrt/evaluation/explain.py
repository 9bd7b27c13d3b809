"""`langrrt explain`: the paper's attention-map figure (DESIGN §7) for one plan.

The plan is the learned planner's (a scene-view model, the shipped default unless `--model`).
The figure shows the map with the search tree and the returned path, then, at the start and at
the returned node, the scene view the network saw with each word's attention map over it, the
panels laid out like the clause's tree (the root at the top, each word above what it modifies).
The maps are recomputed along the returned path exactly as the guide computed them in the search:
the same hidden states carried down the branch, the same clause changes where the stop
probability passed the threshold.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .. import _core
from ..language.tree import parse_sexpr
from ..models.basics import Plan


@dataclass
class Snapshot:
    """The network at one node of the returned path."""

    step: int  #: position on the path (0: the start)
    clause: int  #: the clause it worked on
    plan: Plan  #: that clause's plan
    words: list  #: the words, in the plan's order
    maps: list  #: each word's attention map (G, G)
    stop: float  #: stop probability
    state: object  #: the world state at that node


def along_path(net, episode: dict, world: _core.World, states: list, threshold: float) -> list[Snapshot]:
    """The network along `states` (a path from the start), as the guide ran it."""
    from ..models.cache import SceneCache
    from ..models.view import GRID

    clauses = parse_sexpr(episode["tree"]).clauses
    plans = [Plan.of(c) for c in clauses]
    cache = SceneCache(net, world)
    clause, hidden, out = 0, None, []
    with torch.no_grad():
        for t, s in enumerate(states):
            plan = plans[clause]
            o = cache.step([plan], [s], None if hidden is None else [hidden])[0]
            stop = float(torch.sigmoid(o.stop_logit[0]))
            out.append(Snapshot(t, clause, plan, [k.split("/")[0] for k in plan.keys],
                                [a[0].view(GRID, GRID).numpy() for a in o.attention], stop, s))
            hidden = o.hidden[:, 0]
            if stop >= threshold and clause < len(plans) - 1:  # the child starts the next clause afresh
                clause, hidden = clause + 1, None
    return out


def tree_layout(plan: Plan) -> list[tuple[float, int]]:
    """(column, row) of each word: leaves left to right in reading order, a parent centred over
    its children, the root in row 0."""
    n = plan.words
    depth = [0] * n
    for j in range(n - 1, -1, -1):  # post-order: parents come after their children
        for k in plan.children[j]:
            depth[k] = depth[j] + 1
    col: list[float] = [0.0] * n
    leaves = 0
    for j in range(n):
        if plan.children[j]:
            col[j] = float(np.mean([col[k] for k in plan.children[j]]))
        else:
            col[j] = float(leaves)
            leaves += 1
    return [(c, d) for c, d in zip(col, depth)]


def figure(world: _core.World, result, snapshots: list[Snapshot], title: str, path: str | Path) -> dict:
    """Draw and write the PNG; returns its size and panel count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..models.view import SCENE_PPM, SCENE_SIZE
    from ..render import draw_plan, save_figure

    shown = [snapshots[0], snapshots[-1]] if len(snapshots) > 1 else [snapshots[0]]
    scenes = [world.observe_scene(s.state, SCENE_SIZE, SCENE_PPM) for s in shown]  # what the network saw there
    layouts = [tree_layout(s.plan) for s in shown]
    cols = [int(max(c for c, _ in lay)) + 1 for lay in layouts]
    rows = [max(r for _, r in lay) + 1 for lay in layouts]
    panel = 1.5  # inches a word panel
    width = max(3 * 3.2, sum(c * panel for c in cols) + 0.4 * len(shown))
    height = 3.4 + max(rows) * (panel + 0.25) + 0.4
    fig = plt.figure(figsize=(width, height))
    top = 3.4 / height
    half = SCENE_SIZE / 2 / SCENE_PPM
    cx, cy = world.scene_centre(SCENE_SIZE, SCENE_PPM)
    extent = (cx - half, cx + half, cy - half, cy + half)
    xmin, ymin, xmax, ymax = world.bounds

    def crop(ax):  # the map and a margin: the view's dark surround says nothing
        ax.set_xlim(max(extent[0], xmin - 0.6), min(extent[1], xmax + 0.6))
        ax.set_ylim(max(extent[2], ymin - 0.6), min(extent[3], ymax + 0.6))
        ax.axis("off")
    # Row 1: the map with the tree and the path; the scene view at the start and at the end.
    ax = fig.add_axes((0.02, 1 - top + 0.06, 0.3, top - 0.14))
    draw_plan(ax, world, result, f"tree ({result.nodes} nodes) and path ({len(result.moves)} moves)", px_per_m=40.0)
    ax.title.set_fontsize(8)
    panels = 1
    for k, (s, scene) in enumerate(zip(shown, scenes)):
        ax = fig.add_axes((0.35 + 0.33 * k, 1 - top + 0.02, 0.3, top - 0.1))
        ax.imshow(scene, extent=extent)
        x, y, th = s.state.robot_pose
        ax.plot([x], [y], "o", color="k", markersize=4)
        ax.arrow(x, y, 0.4 * np.cos(th), 0.4 * np.sin(th), color="k", width=0.03)
        ax.set_title(("start" if s.step == 0 else f"returned node (step {s.step})") + f": stop {s.stop:.2f}", fontsize=8)
        crop(ax)
        panels += 1
    # Below: each word's map over the scene, laid out like the tree.
    x0 = 0.01
    for s, scene, lay, c in zip(shown, scenes, layouts, cols):
        block_w = c * panel / width
        fig.text(x0, 1 - top - 0.01, ("at the start" if s.step == 0 else "at the returned node")
                 + f", clause {s.clause + 1}", fontsize=9, va="top")
        for j, (word, amap) in enumerate(zip(s.words, s.maps)):
            col, row = lay[j]
            pw, ph = panel / width, panel / height
            ax = fig.add_axes((x0 + col * pw, 1 - top - 0.03 - (row + 1) * (ph + 0.25 / height), pw * 0.95, ph * 0.95))
            ax.imshow(scene, extent=extent)
            ax.imshow(amap, extent=extent, cmap="magma", alpha=0.65, interpolation="nearest")
            ax.set_title(f"{word}  (peak {amap.max() * amap.size:.0f}x uniform)", fontsize=7)
            crop(ax)
            panels += 1
        x0 += block_w + 0.4 / width
    fig.suptitle(title, fontsize=9, y=0.995)
    dpi = 80
    save_figure(fig, path, dpi)
    return {"width": int(round(width * dpi)), "height": int(round(height * dpi)), "panels": panels}


def explain(episode: dict, out: str | Path, model: str | None = None, nodes: int = 500, seed: int = 1,
            progress=None) -> dict:
    """Plan `episode` with the learned planner and draw its attention maps; returns what was drawn.
    `progress` (a callable taking a line), once the inputs are checked: what it is doing."""
    say = progress or (lambda line: None)
    from ..planning.plan import DEFAULTS, default_model, load_cached, plan

    if not episode.get("tree"):
        raise _core.InputError("tree: explain needs an episode with a command")
    world = _core.World(episode["map"])
    folder = model or default_model("ours")
    net = load_cached(folder)
    if getattr(net, "view", "") != "scene":
        raise _core.InputError(f"model: {folder} is not a scene-view model (explain draws the scene view's maps)")
    _core.Oracle(world, episode["tree"])  # a bad tree is refused before any progress line
    say(f"planning with {folder} ({nodes} nodes)")
    result = plan(episode, "ours", nodes=nodes, seed=seed, world=world, model=folder)
    say(f"the word maps along the returned path ({len(result.moves)} moves), then the figure")
    snaps = along_path(net, episode, world, result.states, float(DEFAULTS.get("stop_threshold", 0.5)))
    verdict = {True: "success", False: "failure", None: "no verdict"}[result.success]
    title = f"{episode.get('command') or episode['tree']}  —  {verdict}" + (f": {result.reason}" if result.reason else "")
    drawn = figure(world, result, snaps, title, out)
    drawn.update({"success": result.success, "nodes": result.nodes, "steps": len(result.moves),
                  "words": [s.words for s in (snaps[0], snaps[-1])]})
    return drawn


__all__ = ["Snapshot", "along_path", "explain", "figure", "tree_layout"]
