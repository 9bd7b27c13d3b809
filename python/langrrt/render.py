"""Full-map renders for people: PNG files of an episode's map, state and paths."""

from __future__ import annotations

import os
from typing import Iterable, Sequence

import numpy as np

from . import _core
from .io import write_atomic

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


def draw_plan(ax, world: _core.World, result, title: str = "", px_per_m: float = 60.0, legend: bool = True) -> None:
    """One plan on a matplotlib axis: the map at the start with the search tree and the returned
    path, the robot and the objects at the path's end drawn faint (render_start_end), the robot's
    start and end marked, a legend. `result` is a PlanResult (tree, path, states)."""
    from matplotlib.lines import Line2D

    states = result.states
    image = render_start_end(world, states[0], states[-1], [result.path], px_per_m, result.tree)
    xmin, ymin, xmax, ymax = world.bounds
    ax.imshow(image, extent=(xmin, xmax, ymin, ymax))
    (x0, y0, _), (x1, y1, _) = states[0].robot_pose, states[-1].robot_pose
    ax.plot([x0], [y0], "o", color="k", markersize=4, zorder=3)
    ax.plot([x1], [y1], "o", markerfacecolor="white", markeredgecolor="k", markersize=5, zorder=3)
    # Crop the empty band around the room: what is drawn (walls, door, obstacles, objects at the start
    # and the end, the tree, the path) and a margin.
    m = world.map_json()
    pts = [p for w in m["walls"] for p in (w["a"], w["b"])] + [p for o in m["obstacles"] for p in o["polygon"]]
    pts += [p for p in (m["door"] or {}).values() if isinstance(p, list)]
    pts += [o["pose"][:2] for st in (states[0], states[-1]) for o in world.state_to_json(st)["objects"]]
    pts += [e[:2] for e in result.tree] + [e[2:4] for e in result.tree] + [p[:2] for p in result.path]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    ax.set_xlim(max(xmin, min(xs) - 0.5), min(xmax, max(xs) + 0.5))
    ax.set_ylim(max(ymin, min(ys) - 0.5), min(ymax, max(ys) + 0.5))
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=9)
    if legend:
        rgb = lambda c: tuple(v / 255 for v in c)  # noqa: E731
        handles = [Line2D([], [], color=rgb(TREE_COLOR), lw=1, label="search tree"),
                   Line2D([], [], color=rgb(PATH_COLORS[0]), lw=2.5, label="returned path"),
                   Line2D([], [], ls="", marker="o", color="k", markersize=5, label="start"),
                   Line2D([], [], ls="", marker="o", markerfacecolor="white", markeredgecolor="k", markersize=6,
                          label="end (drawn faint)")]
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=7, frameon=False,
                  handlelength=1.5, columnspacing=1.0)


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


def save_figure(fig, path: str | os.PathLike, dpi: int = 90) -> None:
    """Write a matplotlib figure as PNG, atomically, and close it."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
