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


def legend_text(cells: int) -> str:
    """What the figure's labels mean, written under its map (the figure explains itself), for
    attention maps of `cells` cells."""
    return ("Each word's attention map over the scene the network sees (bright: where the word looks), "
            "laid out like the command's tree, each word above what it modifies. "
            f"\u201cpeak N\u00d7 uniform\u201d: the map's brightest cell holds N times the attention a uniform map "
            f"gives a cell (1/{cells} of it): 1\u00d7 is no preference, {cells}\u00d7 all on one cell. "
            "The stop probability: how sure the network is that the command is done there.")


#: The explain figure's resolution (dots an inch).
DPI = 80


def figure(world: _core.World, result, snapshots: list[Snapshot], title: str, path: str | Path) -> dict:
    """Draw (draw_figure) and write the PNG; returns its size and panel count."""
    from ..render import save_figure

    fig, panels = draw_figure(world, result, snapshots, title)
    width, height = fig.get_size_inches()
    save_figure(fig, path, DPI)
    return {"width": int(round(width * DPI)), "height": int(round(height * DPI)), "panels": panels}


def draw_figure(world: _core.World, result, snapshots: list[Snapshot], title: str):
    """The figure and its panel count. Three columns, sized to what they hold: the map (the tree,
    the path, the referents, the legend and what the labels mean), then for the start and the
    returned node each the scene view the network saw there with, under it, each word's map laid
    out like the tree."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..models.view import SCENE_PPM, SCENE_SIZE
    from ..render import draw_plan

    shown = [snapshots[0], snapshots[-1]] if len(snapshots) > 1 else [snapshots[0]]
    clauses = len(parse_sexpr(result.command_tree).clauses)
    scenes = [world.observe_scene(s.state, SCENE_SIZE, SCENE_PPM) for s in shown]  # what the network saw there
    layouts = [tree_layout(s.plan) for s in shown]
    half = SCENE_SIZE / 2 / SCENE_PPM
    cx, cy = world.scene_centre(SCENE_SIZE, SCENE_PPM)
    extent = (cx - half, cx + half, cy - half, cy + half)
    xmin, ymin, xmax, ymax = world.bounds
    # The map and a margin: the view's dark surround says nothing.
    view = (max(extent[0], xmin - 0.6), min(extent[1], xmax + 0.6),
            max(extent[2], ymin - 0.6), min(extent[3], ymax + 0.6))
    aspect = (view[3] - view[2]) / (view[1] - view[0])
    # Sizes in inches.
    pad, label = 0.15, 0.28  # between panels; a panel's title
    word, scene, plan_w = 1.3, 2.3, 3.0  # a word's map; a scene view; the map
    blocks = [max(scene, (int(max(c for c, _ in lay)) + 1) * word) for lay in layouts]
    rows = [max(r for _, r in lay) + 1 for lay in layouts]
    width = pad + plan_w + sum(2 * pad + w for w in blocks) + pad
    heads = textwrap.wrap(title, int(width * 11))
    top = 0.22 * len(heads) + 0.15
    column = [2 * label + scene * aspect + label + r * (label + word * aspect) for r in rows]
    notes = textwrap.wrap(legend_text(int(snapshots[0].maps[0].size)), int(plan_w * 15))
    left = label + plan_w * aspect + 0.75 + 0.14 * len(notes)  # the map, its legend, the notes
    height = top + max(column + [left]) + pad
    fig = plt.figure(figsize=(width, height))

    def axes(x: float, y: float, w: float, h: float):  # inches from the top left corner
        return fig.add_axes((x / width, 1 - (y + h) / height, w / width, h / height))

    def crop(ax):
        ax.set_xlim(view[0], view[1])
        ax.set_ylim(view[2], view[3])
        ax.axis("off")

    ax = axes(pad, top + label, plan_w, plan_w * aspect)
    draw_plan(ax, world, result, f"search tree ({result.nodes} nodes) and path ({len(result.moves)} moves)",
              px_per_m=40.0)
    ax.title.set_fontsize(8)
    fig.text(pad / width, 1 - (top + label + plan_w * aspect + 0.75) / height, "\n".join(notes), fontsize=6.5,
             va="top", ha="left", color="0.25")
    panels = 1
    x0 = pad + plan_w + 2 * pad
    for s, scene_img, lay, block, r in zip(shown, scenes, layouts, blocks, rows):
        where = "at the start" if s.step == 0 else f"at the returned node (move {s.step})"
        ax = axes(x0 + (block - scene) / 2, top + 2 * label, scene, scene * aspect)
        ax.imshow(scene_img, extent=extent)
        x, y, th = s.state.robot_pose
        ax.plot([x], [y], "o", color="k", markersize=4)
        ax.arrow(x, y, 0.4 * np.cos(th), 0.4 * np.sin(th), color="k", width=0.03)
        ax.set_title(f"{where}\nstop probability {s.stop:.2f}", fontsize=8)
        crop(ax)
        panels += 1
        y_words = top + 2 * label + scene * aspect + label
        fig.text(x0 / width, 1 - (y_words - 0.05) / height, "each word's map there" +
                 (f" (clause {s.clause + 1} of {clauses})" if clauses > 1 else ""), fontsize=8, va="bottom")
        span = (int(max(c for c, _ in lay)) + 1) * word
        for (col, row), name, amap in zip(lay, s.words, s.maps):
            ax = axes(x0 + (block - span) / 2 + col * word, y_words + label + row * (label + word * aspect),
                      word * 0.95, word * aspect * 0.95)
            ax.imshow(scene_img, extent=extent)
            ax.imshow(amap, extent=extent, cmap="magma", alpha=0.65, interpolation="nearest")
            ax.set_title(f"{name}: peak {amap.max() * amap.size:.0f}\u00d7 uniform", fontsize=7)
            crop(ax)
            panels += 1
        x0 += block + 2 * pad
    fig.suptitle("\n".join(heads), fontsize=10, y=1 - 0.08 / height, va="top")
    return fig, panels


def explain(episode: dict, out: str | Path, model: str | None = None, nodes: int = 500, seed: int = 1,
            progress=None, command: str | None = None) -> dict:
    """Plan `episode`'s command (or `command`, words, on its map: planning.plan.resolve_command) with
    the learned planner and draw its attention maps; returns what was drawn. `progress` (a callable
    taking a line), once the inputs are checked: what it is doing."""
    say = progress or (lambda line: None)
    from ..planning.plan import DEFAULTS, default_model, load_cached, plan, resolve_command
    from ..render import verdict_text

    cmd = resolve_command(episode, command)
    if not cmd.tree:
        raise _core.InputError("tree: explain needs an episode with a command")
    episode = dict(episode, command=cmd.text, tree=cmd.tree)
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
    what = f"\u201c{cmd.text}\u201d  {cmd.tree}" if cmd.text else cmd.tree
    title = f"{what}  \u2014  Ours: {verdict_text(result.success, result.reason)}"
    drawn = figure(world, result, snaps, title, out)
    drawn.update({"success": result.success, "nodes": result.nodes, "steps": len(result.moves),
                  "words": [s.words for s in (snaps[0], snaps[-1])], "command": cmd.text, "tree": cmd.tree,
                  "substitutions": [s.to_json() for s in cmd.substitutions]})
    drawn["parse"] = cmd  # (the CLI prints it; popped before the JSON)
    return drawn


__all__ = ["Snapshot", "along_path", "draw_figure", "explain", "figure", "legend_text", "tree_layout"]
