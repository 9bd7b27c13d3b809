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
