#pragma once
// Which scene features a change to the scene view can reach, and the views' distinct windows
// (issues: layout, grounding): the one source of the incremental-feature arithmetic, used by the
// C++ TorchScript guide and, through `_core`, by the Python feature cache. Both guides must agree
// to the bit, so neither keeps a copy of its own. The numbers are the CNN's, never this file's:
// each scene CNN states its own geometry (python/langrrt/models/cnn.py: `geometry`), which travels
// in model.pt and the export's manifest.

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

namespace langrrt {

/// The receptive field of a CNN whose features a crop of the view recomputes (the patch CNN's
/// "crop" geometry): output cell i reads pixel rows cell_px*i - reach_after .. cell_px*i +
/// reach_before, and a crop's own zero padding reaches `halo` cells in from its edge.
struct SceneReach {
  int cell_px;       ///< view pixels a side per feature cell
  int reach_before;  ///< a change at pixel row y reaches cells from ceil((y - reach_before) / cell_px) ...
  int reach_after;   ///< ... to floor((y + reach_after) / cell_px)
  int halo;          ///< cells recomputed around a window, then discarded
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
                                       const SceneReach& reach);

/// A CNN whose every cell reads only its own cell_px square and a halo of halo_px pixels (the
/// sparse detector's "windows" geometry): the cell's features are a function of that window's
/// bytes and of which image borders it touches, so equal windows need computing once.
struct WindowGeometry {
  int cell_px;        ///< view pixels a side per feature cell
  int halo_px;        ///< pixels beyond the cell that the CNN's layers reach
  uint8_t pad_value;  ///< what the view is padded with beyond its edges (the value that centres to zero)
  int side() const { return cell_px + 2 * halo_px; }
};

/// The distinct windows of the views of one episode, each kept once (python/langrrt/models/cnn.py:
/// SparseDetectorCNN.windows does the same within a training batch). `add` maps every cell of a
/// view to its window's row, appending the windows not seen before, in the order of their first
/// cell, so a caller computes features for the new rows only. Keyed by a 64-bit hash of the
/// window's bytes and border class, every match checked byte for byte.
class WindowCache {
 public:
  /// Views are size x size x 3 bytes; throws InputError unless size is a multiple of cell_px.
  WindowCache(const WindowGeometry& geometry, int size);

  /// The rows of the view's grid*grid cells (row-major) in `cells`; returns how many rows the view
  /// added. The new rows' windows are `window(r)` for r in [rows() - added, rows()).
  int add(const uint8_t* view, std::vector<int32_t>& cells);
  /// As add, given an earlier view `before` and its cells' rows `before_cells`: only the cells
  /// whose windows hold a pixel that differs between the two are gathered and looked up again,
  /// the rest keep their rows. The same rows, in the same order, as add(view) (the cells it skips
  /// hold windows already kept). Returns -1, with `cells` untouched, where the views are equal.
  int add(const uint8_t* view, std::vector<int32_t>& cells, const uint8_t* before,
          const std::vector<int32_t>& before_cells);
  /// Windows kept.
  int rows() const { return static_cast<int>(border_.size()); }
  /// Row r's window: 3 x side x side bytes, channels first (the CNN's layout).
  const uint8_t* window(int r) const { return bytes_.data() + static_cast<size_t>(r) * window_bytes_; }
  /// Row r's border class: 3 * (0 top, 1 inside, 2 bottom) + (0 left, 1 inside, 2 right).
  int64_t border(int r) const { return border_[static_cast<size_t>(r)]; }
  int grid() const { return grid_; }
  int size() const { return size_; }
  int side() const { return geometry_.side(); }

 private:
  WindowGeometry geometry_;                         ///< the CNN's window geometry
  int size_, grid_;                                 ///< view pixels a side, cells a side
  size_t window_bytes_;                             ///< 3 * side * side
  std::vector<uint8_t> bytes_;                      ///< every row's window, back to back
  std::vector<int64_t> border_;                     ///< every row's border class
  std::unordered_multimap<uint64_t, int> index_;    ///< hash -> rows with it
  std::vector<uint8_t> scratch_;                    ///< one window being gathered

  /// Cell (i, j)'s window gathered from `view` and found among the rows, or appended as a new row.
  int rowOf(const uint8_t* view, int i, int j);
};

}  // namespace langrrt
