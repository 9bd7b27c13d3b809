"""Full-map renders for people: PNG files of an episode's map, state and paths."""

from __future__ import annotations

import os
from typing import Any, Iterable, Sequence

import numpy as np

from . import _core
from .io import write_atomic

#: The resolution figures are written at unless told (dots an inch).
FIGURE_DPI = 90

#: Colours of path overlays, in order.
PATH_COLORS = [(20, 20, 160), (200, 0, 120), (0, 110, 60), (120, 70, 0)]


#: Colour of search-tree edges.
TREE_COLOR = (120, 160, 200)


def render_state(world: _core.World, state: _core.State | None = None,
                 paths: Iterable[Sequence[Sequence[float]]] = (), px_per_m: float = 80.0,
                 tree: Iterable[Sequence[float]] = ()) -> np.ndarray:
    """(H, W, 3) uint8 of the map in `state` (the initial state by default) with a search tree
    (edges x0, y0, x1, y1) and `paths` (each a sequence of (x, y[, ...]) points) drawn over it."""
    state = world.initial_state() if state is None else state
    overlays = [([(e[0], e[1]), (e[2], e[3])], TREE_COLOR, 0.012) for e in tree]
    for i, path in enumerate(paths):
        pts = [(float(p[0]), float(p[1])) for p in path]
        overlays.append((pts, PATH_COLORS[i % len(PATH_COLORS)], 0.03))
    return world.render_map(state, px_per_m, overlays)


#: How strongly the robot and the objects at a path's end are drawn over its start (0: not at all).
END_ALPHA = 0.4


def render_start_end(world: _core.World, start: _core.State, end: _core.State,
                     paths: Iterable[Sequence[Sequence[float]]] = (), px_per_m: float = 80.0,
                     tree: Iterable[Sequence[float]] = ()) -> np.ndarray:
    """(H, W, 3) uint8: the map at `start` with the tree and `paths` over it, and what stands
    elsewhere at `end` (the robot, what it moved) drawn faint over that, with a solid outline."""
    drawn = render_state(world, start, paths, px_per_m, tree)
    base = world.render_map(start, px_per_m, []).astype(np.int16)
    final = world.render_map(end, px_per_m, []).astype(np.int16)
    floor = np.array([np.bincount(base[..., c].ravel(), minlength=256).argmax() for c in range(3)], np.int16)
    # The end's own pixels: where it differs from the start and is not floor (not what a thing left behind).
    mask = (np.abs(final - base).max(axis=2) > 10) & (np.abs(final - floor).max(axis=2) > 24)
    if not mask.any():
        return drawn
    inner = mask.copy()  # the mask shrunk by a pixel: what is left of it is the outline
    inner[1:] &= mask[:-1]
    inner[:-1] &= mask[1:]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    out = drawn.astype(np.float32)
    out[inner] = (1 - END_ALPHA) * out[inner] + END_ALPHA * final[inner]
    edge = mask & ~inner
    out[edge] = final[edge]
    return out.round().astype(np.uint8)


#: How the objects a command refers to are outlined (matplotlib): a ring around each, in a colour
#: neither an object (red, green, blue, pink, yellow, black, purple, orange) nor the robot (grey, teal
#: fingers) has, over a dark one that keeps it visible on the floor; the patient solid, a landmark dashed.
REFERENT_COLOR = "#ff00ff"
REFERENT_STYLE = {"patient": "-", "landmark": "--"}
REFERENT_LABEL = {"patient": "what the command acts on", "landmark": "a landmark it names"}
#: The robot's start and end (matplotlib markers, at its centre): big enough to find on a 10 m map;
#: the end's hollow, so that what the robot holds there shows through.
START_MARKER: dict[str, Any] = {"marker": "o", "markerfacecolor": "#2ca02c", "markeredgecolor": "k", "markersize": 9}
END_MARKER: dict[str, Any] = {"marker": "s", "markerfacecolor": "none", "markeredgecolor": "#d62728", "markeredgewidth": 2.5,
              "markersize": 12}


def referents(world: _core.World, tree: str) -> list[tuple[int, str]]:
    """(object index, role) of each object the command refers to, as the oracle resolves it in
    the initial state: each clause's patient ("patient"), and the landmarks its destination and
    relations name ("landmark"). Empty without a tree."""
    from .language.lexicon import PREPOSITIONS, RELATIONS
    from .language.tree import parse_sexpr

    if not tree:
        return []
    oracle = _core.Oracle(world, tree)
    roles: dict[int, str] = {}

    def landmarks(node) -> None:
        if node.word in RELATIONS:  # (left_of X Y): Y is a landmark; X may hold relations of its own
            for i in oracle.resolve(str(node.children[1])):
                roles.setdefault(i, "landmark")
            landmarks(node.children[0])
            landmarks(node.children[1])
        else:
            for child in node.children:
                landmarks(child)

    for clause in parse_sexpr(tree).clauses:
        patient, *rest = clause.children
        for i in oracle.resolve(str(patient)):
            roles[i] = "patient"
        landmarks(patient)
        for pp in rest:
            if pp.word in PREPOSITIONS:  # (towards Y), (away_from Y)
                for i in oracle.resolve(str(pp.children[0])):
                    roles.setdefault(i, "landmark")
                landmarks(pp.children[0])
    return sorted(roles.items())


def verdict_text(success: bool | None, reason: str = "") -> str:
    """A verdict in words, with the oracle's reason where it is not satisfied."""
    if success is None:
        return "no command to judge"
    return "satisfied" if success else "not satisfied" + (f": {reason}" if reason else "")


def draw_plan(ax, world: _core.World, result, title: str = "", px_per_m: float = 60.0, legend: bool = True) -> None:
    """One plan on a matplotlib axis (draw_map): `result` a PlanResult (its states, path, search
    tree and the tree it planned, whose referents are outlined)."""
    draw_map(ax, world, result.states[0], result.states[-1], result.path, result.tree,
             referents(world, result.command_tree), title, px_per_m, legend)


def draw_map(ax, world: _core.World, start: _core.State, end: _core.State | None = None,
             path: Sequence[Sequence[float]] = (), tree: Iterable[Sequence[float]] = (),
             refs: Sequence[tuple[int, str]] = (), title: str = "", px_per_m: float = 60.0,
             legend: bool = True) -> None:
    """The map at `start` on a matplotlib axis, with the search tree and the path over it, the
    robot and the objects at `end` drawn faint (render_start_end), the objects the command refers
    to outlined where they stand at the start (`refs`: referents()), the robot's start and end
    marked, and a legend of what is drawn below the axis."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    from .shapes import object_radius

    end = start if end is None else end
    tree = list(tree)
    path = [tuple(p) for p in path]
    image = render_start_end(world, start, end, [path] if path else [], px_per_m, tree)
    xmin, ymin, xmax, ymax = world.bounds
    ax.imshow(image, extent=(xmin, xmax, ymin, ymax))
    specs = world.map_json()["objects"]
    placed = world.state_to_json(start)["objects"]
    for i, role in refs:
        x, y = placed[i]["pose"][:2]
        r = object_radius(specs[i]) + 0.1
        for colour, width in (("k", 4.0), (REFERENT_COLOR, 2.2)):
            ax.add_patch(Circle((x, y), r, fill=False, edgecolor=colour, lw=width, ls=REFERENT_STYLE[role], zorder=4,
                                label=f"referent:{role}" if colour != "k" else None))
    moved = end.robot_pose[:2] != start.robot_pose[:2]
    (x0, y0, _), (x1, y1, _) = start.robot_pose, end.robot_pose
    ax.plot([x0], [y0], ls="", zorder=5, **START_MARKER)
    if moved:
        ax.plot([x1], [y1], ls="", zorder=5, **END_MARKER)
    # Crop the empty band around the room: what is drawn (walls, door, obstacles, objects at the start
    # and the end, the tree, the path) and a margin.
    m = world.map_json()
    pts = [p for w in m["walls"] for p in (w["a"], w["b"])] + [p for o in m["obstacles"] for p in o["polygon"]]
    pts += [p for p in (m["door"] or {}).values() if isinstance(p, list)]
    pts += [o["pose"][:2] for st in (start, end) for o in world.state_to_json(st)["objects"]]
    pts += [e[:2] for e in tree] + [e[2:4] for e in tree] + [p[:2] for p in path] + [(x0, y0), (x1, y1)]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    ax.set_xlim(max(xmin, min(xs) - 0.5), min(xmax, max(xs) + 0.5))
    ax.set_ylim(max(ymin, min(ys) - 0.5), min(ymax, max(ys) + 0.5))
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=9)
    if legend:
        rgb = lambda c: tuple(v / 255 for v in c)  # noqa: E731
        handles = []
        if tree:
            handles.append(Line2D([], [], color=rgb(TREE_COLOR), lw=1, label="search tree"))
        if len(path) > 1:
            handles.append(Line2D([], [], color=rgb(PATH_COLORS[0]), lw=2.5, label="returned path"))
        handles.append(Line2D([], [], ls="", label="robot at the start", **START_MARKER))
        if moved:
            handles.append(Line2D([], [], ls="", label="robot at the end (drawn faint)", **END_MARKER))
        for role in REFERENT_STYLE:
            if any(r == role for _, r in refs):
                handles.append(Line2D([], [], color=REFERENT_COLOR, lw=2.2, ls=REFERENT_STYLE[role],
                                      label=REFERENT_LABEL[role]))
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=7, frameon=False,
                  handlelength=2.0, columnspacing=1.0)


def map_figure(world: _core.World, start: _core.State | None = None, end: _core.State | None = None,
               path: Sequence[Sequence[float]] = (), tree: Iterable[Sequence[float]] = (), command: str | None = None,
               command_tree: str = "", verdict: str = "", px_per_m: float = 80.0):
    """A picture of one map that explains itself (langrrt render, langrrt plan --render): draw_map's
    panel at about `px_per_m` pixels a metre, under a title with the command, its tree and
    `verdict` (verdict_text; "" for none), with the legend below. Returns the matplotlib figure
    (save_figure writes it)."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    start = world.initial_state() if start is None else start
    xmin, ymin, xmax, ymax = world.bounds
    width = max(4.0, (xmax - xmin) * px_per_m / FIGURE_DPI)
    plot_h = (ymax - ymin) * px_per_m / FIGURE_DPI
    chars = int(width * 13)  # (at 10 points)
    lines = (textwrap.wrap(f"\u201c{command}\u201d", chars) if command else []) + (
        textwrap.wrap(command_tree, chars) if command_tree else ["no command"]) + textwrap.wrap(verdict, chars)
    top, bottom = 0.2 * len(lines) + 0.15, 0.75  # inches: the title's lines; the legend's rows
    fig = plt.figure(figsize=(width, plot_h + top + bottom))
    height = plot_h + top + bottom
    ax = fig.add_axes((0.01, bottom / height, 0.98, plot_h / height))
    draw_map(ax, world, start, end, path, tree, referents(world, command_tree), px_per_m=px_per_m)
    fig.suptitle("\n".join(lines), fontsize=10, y=1 - 0.06 / height, va="top")
    return fig


def side_by_side(images: Sequence[np.ndarray], gap: int = 8) -> np.ndarray:
    """Images next to each other on a white background."""
    h = max(im.shape[0] for im in images)
    w = sum(im.shape[1] for im in images) + gap * (len(images) - 1)
    out = np.full((h, w, 3), 255, np.uint8)
    x = 0
    for im in images:
        out[: im.shape[0], x: x + im.shape[1]] = im
        x += im.shape[1] + gap
    return out


def encode_png(image: np.ndarray) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 RGB image (Pillow)."""
    import io

    from PIL import Image

    img = np.ascontiguousarray(image)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image: expected (H, W, 3) uint8, got {img.shape} {img.dtype}")
    buf = io.BytesIO()
    Image.fromarray(img, "RGB").save(buf, format="PNG")
    return buf.getvalue()


def save_png(path: str | os.PathLike, image: np.ndarray) -> None:
    """Writes an (H, W, 3) uint8 image as a PNG file, atomically."""
    write_atomic(path, encode_png(image))


def save_figure(fig, path: str | os.PathLike, dpi: int = FIGURE_DPI) -> None:
    """Write a matplotlib figure as PNG, atomically, and close it."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
