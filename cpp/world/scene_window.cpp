#include "world/scene_window.h"

#include <algorithm>
#include <cstring>

namespace langrrt {

std::optional<SceneWindow> sceneWindow(const uint8_t* a, const uint8_t* b, int size, int grid, const SceneReach& r) {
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
  auto lo = [&r](int p) { return p <= r.reach_before ? 0 : (p - r.reach_before + r.cell_px - 1) / r.cell_px; };
  auto hi = [&r, grid](int p) { return std::min(grid - 1, (p + r.reach_after) / r.cell_px); };
  SceneWindow w{};
  w.i0 = lo(y0), w.i1 = hi(y1), w.j0 = lo(x0), w.j1 = hi(x1);
  w.a0 = std::max(0, w.i0 - r.halo), w.a1 = std::min(grid - 1, w.i1 + r.halo);
  w.b0 = std::max(0, w.j0 - r.halo), w.b1 = std::min(grid - 1, w.j1 + r.halo);
  w.whole = (w.i1 - w.i0 + 1) * (w.j1 - w.j0 + 1) > grid * grid / 4;
  return w;
}

}  // namespace langrrt
