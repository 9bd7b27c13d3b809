#pragma once
// Which scene features a change to the scene view can reach (issue: layout): the one source of
// the incremental-window arithmetic, used by the C++ TorchScript guide and, through
// `_core.scene_window`, by the Python feature cache. Both guides must agree to the bit, so neither
// keeps a copy of its own.

#include <cstdint>
#include <optional>

namespace langrrt {

/// The receptive field of the shipped scene CNN (python/langrrt/models/cnn.py: a 4-px patch, then
/// two 3x3 convolutions, the first of stride 2): output cell i reads pixel rows
/// cell_px*i - reach_after .. cell_px*i + reach_before, and a crop's own zero padding reaches
/// `halo` cells in from its edge.
struct SceneReach {
  int cell_px = 8;        ///< view pixels a side per feature cell
  int reach_before = 15;  ///< a change at pixel row y reaches cells from ceil((y - 15) / 8) ...
  int reach_after = 12;   ///< ... to floor((y + 12) / 8)
  int halo = 2;           ///< cells recomputed around a window, then discarded
};

/// A window of feature cells whose features can differ between two views, inclusive bounds.
struct SceneWindow {
  int i0, i1, j0, j1;  ///< the changed cells: rows i0..i1, columns j0..j1
  int a0, a1, b0, b1;  ///< the cells of the crop that recomputes them (the window and its halo)
  bool whole;          ///< the window covers more than a quarter of the grid: run the whole CNN instead
  /// The crop in view pixels: rows y0..y1-1, columns x0..x1-1.
  int y0(const SceneReach& r) const { return r.cell_px * a0; }
  int y1(const SceneReach& r) const { return r.cell_px * (a1 + 1); }
  int x0(const SceneReach& r) const { return r.cell_px * b0; }
  int x1(const SceneReach& r) const { return r.cell_px * (b1 + 1); }
};

/// The cells whose features differ between the scene views `before` and `after` (size*size*3
/// bytes each, row-major RGB) on a grid x grid feature map, or nothing if the views are equal.
std::optional<SceneWindow> sceneWindow(const uint8_t* before, const uint8_t* after, int size, int grid,
                                       const SceneReach& reach = SceneReach{});

}  // namespace langrrt
