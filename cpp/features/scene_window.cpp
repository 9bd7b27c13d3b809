#include "features/scene_window.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "world/errors.h"

namespace langrrt {

namespace {

/// The pixels that differ between two size x size RGB views: rows y0..y1, columns x0..x1
/// (inclusive), or nothing where the views are equal.
struct PixelBox {
  int y0, y1, x0, x1;
};

std::optional<PixelBox> changedPixels(const uint8_t* a, const uint8_t* b, int size) {
  int y0 = -1, y1 = -1, x0 = size, x1 = -1;
  const size_t row_bytes = static_cast<size_t>(size) * 3;
  for (int y = 0; y < size; ++y) {
    const uint8_t* ra = a + static_cast<size_t>(y) * row_bytes;
    const uint8_t* rb = b + static_cast<size_t>(y) * row_bytes;
    if (std::memcmp(ra, rb, row_bytes) == 0) continue;
    if (y0 < 0) y0 = y;
    y1 = y;
    for (int x = 0; x < size; ++x)
      if (ra[3 * x] != rb[3 * x] || ra[3 * x + 1] != rb[3 * x + 1] || ra[3 * x + 2] != rb[3 * x + 2]) {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
      }
  }
  if (y0 < 0) return std::nullopt;
  return PixelBox{y0, y1, x0, x1};
}

}  // namespace

std::optional<SceneWindow> sceneWindow(const uint8_t* a, const uint8_t* b, int size, int grid, const SceneReach& r) {
  const std::optional<PixelBox> box = changedPixels(a, b, size);
  if (!box) return std::nullopt;
  const int y0 = box->y0, y1 = box->y1, x0 = box->x0, x1 = box->x1;
  auto lo = [&r](int p) { return p <= r.reach_before ? 0 : (p - r.reach_before + r.cell_px - 1) / r.cell_px; };
  auto hi = [&r, grid](int p) { return std::min(grid - 1, (p + r.reach_after) / r.cell_px); };
  SceneWindow w{};
  w.i0 = lo(y0), w.i1 = hi(y1), w.j0 = lo(x0), w.j1 = hi(x1);
  w.a0 = std::max(0, w.i0 - r.halo), w.a1 = std::min(grid - 1, w.i1 + r.halo);
  w.b0 = std::max(0, w.j0 - r.halo), w.b1 = std::min(grid - 1, w.j1 + r.halo);
  w.whole = (w.i1 - w.i0 + 1) * (w.j1 - w.j0 + 1) > grid * grid / 4;
  return w;
}

WindowCache::WindowCache(const WindowGeometry& g, int size) : geometry_(g), size_(size) {
  if (g.cell_px < 1 || g.halo_px < 0 || size < g.cell_px || size % g.cell_px != 0)
    throw InputError("window geometry: the view's " + std::to_string(size) + " pixels are not a whole number of " +
                     std::to_string(g.cell_px) + "-pixel cells (or the halo is negative)");
  grid_ = size / g.cell_px;
  window_bytes_ = static_cast<size_t>(3) * g.side() * g.side();
  scratch_.resize(window_bytes_);
}

int WindowCache::add(const uint8_t* view, std::vector<int32_t>& cells) {
  const int before = rows();
  cells.resize(static_cast<size_t>(grid_) * grid_);
  for (int i = 0; i < grid_; ++i)
    for (int j = 0; j < grid_; ++j) cells[static_cast<size_t>(i) * grid_ + j] = rowOf(view, i, j);
  return rows() - before;
}

int WindowCache::add(const uint8_t* view, std::vector<int32_t>& cells, const uint8_t* before,
                     const std::vector<int32_t>& before_cells) {
  if (before_cells.size() != static_cast<size_t>(grid_) * grid_)
    throw InputError("window cache: the earlier view's cells are not this grid's");
  const std::optional<PixelBox> box = changedPixels(before, view, size_);
  if (!box) return -1;
  const int y0 = box->y0, y1 = box->y1, x0 = box->x0, x1 = box->x1;
  // Cell i's window spans pixels c*i - h .. c*i + c - 1 + h: a pixel p lies in the windows of
  // cells ceil((p - c + 1 - h) / c) .. floor((p + h) / c).
  const int c = geometry_.cell_px, h = geometry_.halo_px;
  auto floorDiv = [](int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
  const int i0 = std::max(0, -floorDiv(-(y0 - c + 1 - h), c)), i1 = std::min(grid_ - 1, floorDiv(y1 + h, c));
  const int j0 = std::max(0, -floorDiv(-(x0 - c + 1 - h), c)), j1 = std::min(grid_ - 1, floorDiv(x1 + h, c));
  const int first = rows();
  cells = before_cells;
  for (int i = i0; i <= i1; ++i)
    for (int j = j0; j <= j1; ++j) cells[static_cast<size_t>(i) * grid_ + j] = rowOf(view, i, j);
  return rows() - first;
}

int WindowCache::rowOf(const uint8_t* view, int i, int j) {
  const int c = geometry_.cell_px, h = geometry_.halo_px, s = geometry_.side();
  // Gather the window channels first; FNV-1a over its bytes, then its border class.
  uint64_t hash = 1469598103934665603ull;
  const int y0 = c * i - h, x0 = c * j - h;
  for (int ch = 0; ch < 3; ++ch)
    for (int y = 0; y < s; ++y) {
      uint8_t* out = scratch_.data() + (static_cast<size_t>(ch) * s + y) * s;
      const int py = y0 + y;
      for (int x = 0; x < s; ++x) {
        const int px = x0 + x;
        const uint8_t v = (py < 0 || py >= size_ || px < 0 || px >= size_)
                              ? geometry_.pad_value
                              : view[(static_cast<size_t>(py) * size_ + px) * 3 + ch];
        out[x] = v;
        hash = (hash ^ v) * 1099511628211ull;
      }
    }
  const int64_t border = 3 * ((i > 0) + (i == grid_ - 1)) + ((j > 0) + (j == grid_ - 1));
  hash = (hash ^ static_cast<uint64_t>(border)) * 1099511628211ull;
  auto range = index_.equal_range(hash);
  for (auto it = range.first; it != range.second; ++it)
    if (border_[static_cast<size_t>(it->second)] == border &&
        std::memcmp(window(it->second), scratch_.data(), window_bytes_) == 0)
      return it->second;
  const int row = rows();
  bytes_.insert(bytes_.end(), scratch_.begin(), scratch_.end());
  border_.push_back(border);
  index_.emplace(hash, row);
  return row;
}

}  // namespace langrrt
