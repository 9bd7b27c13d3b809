"""The world's shapes, colours and sizes as the C++ core defines them (cpp/world/shapes.cpp): read
from langrrt._core once, here, by every Python module that needs them (the lexicon's nouns and
colours are these too)."""

from __future__ import annotations

from . import _core

#: Per shape, in the core's order: graspable, pushable, fixed, extents, radii, footprints.
SHAPE_TABLE: dict[str, dict] = {row["name"]: row for row in _core.shape_table()}
SHAPES: tuple[str, ...] = tuple(SHAPE_TABLE)
#: Per colour, in the core's order: its (r, g, b) in the renders.
COLOR_RGB: dict[str, tuple[int, int, int]] = _core.color_table()
COLORS: tuple[str, ...] = tuple(COLOR_RGB)
SIZES: tuple[str, ...] = tuple(_core.vocabulary()["size"])


def shape_radius(shape: str, size: str) -> float:
    """The bounding radius of a shape at a size (m)."""
    return SHAPE_TABLE[shape]["radius_big" if size == "big" else "radius_small"]


def object_radius(obj: dict) -> float:
    """The bounding radius of a map object ({"shape", "size", ...})."""
    return shape_radius(obj["shape"], obj["size"])
