#include "world/canvas.h"

#include <algorithm>
#include <cmath>

namespace langrrt {

Canvas::Canvas(uint8_t* pixels, int width, int height) : pixels_(pixels), width_(width), height_(height) {}

void Canvas::setTransform(double a, double b, double c, double d, double e, double f) {
  a_ = a, b_ = b, c_ = c, d_ = d, e_ = e, f_ = f;
}

void Canvas::clear(RGB color) {
  const size_t n = static_cast<size_t>(width_) * height_;
  for (size_t i = 0; i < n; ++i) std::copy(color.begin(), color.end(), pixels_ + 3 * i);
}

void Canvas::span(int row, double xl, double xr, RGB color) {
  // Pixel i is covered when its centre i + 0.5 lies in [xl, xr].
  const int i0 = std::max(0, static_cast<int>(std::ceil(xl - 0.5)));
  const int i1 = std::min(width_ - 1, static_cast<int>(std::floor(xr - 0.5)));
  uint8_t* p = pixels_ + (static_cast<size_t>(row) * width_ + i0) * 3;
  for (int i = i0; i <= i1; ++i, p += 3) {
    p[0] = color[0];
    p[1] = color[1];
    p[2] = color[2];
  }
}

void Canvas::fillPixelConvex(const Vec2* pts, size_t n, RGB color) {
  double ymin = pts[0].y, ymax = pts[0].y, xmin = pts[0].x, xmax = pts[0].x;
  for (size_t i = 1; i < n; ++i) {
    ymin = std::min(ymin, pts[i].y);
    ymax = std::max(ymax, pts[i].y);
    xmin = std::min(xmin, pts[i].x);
    xmax = std::max(xmax, pts[i].x);
  }
  if (xmax < 0 || ymax < 0 || xmin > width_ || ymin > height_) return;
  const int r0 = std::max(0, static_cast<int>(std::ceil(ymin - 0.5)));
  const int r1 = std::min(height_ - 1, static_cast<int>(std::floor(ymax - 0.5)));
  for (int r = r0; r <= r1; ++r) {
    const double y = r + 0.5;
    double xl = 1e300, xr = -1e300;
    for (size_t i = 0; i < n; ++i) {
      const Vec2& p = pts[i];
      const Vec2& q = pts[(i + 1) % n];
      if ((p.y <= y && q.y >= y) || (q.y <= y && p.y >= y)) {
        double x;
        if (q.y == p.y) {
          xl = std::min(xl, std::min(p.x, q.x));
          xr = std::max(xr, std::max(p.x, q.x));
          continue;
        }
        x = p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y);
        xl = std::min(xl, x);
        xr = std::max(xr, x);
      }
    }
    if (xl <= xr) span(r, xl, xr, color);
  }
}

void Canvas::fillConvex(const Polygon& world, RGB color) {
  Vec2 pts[64];
  const size_t n = std::min<size_t>(world.size(), 64);
  for (size_t i = 0; i < n; ++i) pts[i] = toPixel(world[i]);
  fillPixelConvex(pts, n, color);
}

void Canvas::fillDisc(Vec2 centre, double radius, RGB color) {
  const Vec2 c = toPixel(centre);
  const double r = radius * scale();
  const int r0 = std::max(0, static_cast<int>(std::ceil(c.y - r - 0.5)));
  const int r1 = std::min(height_ - 1, static_cast<int>(std::floor(c.y + r - 0.5)));
  for (int row = r0; row <= r1; ++row) {
    const double dy = row + 0.5 - c.y;
    const double h2 = r * r - dy * dy;
    if (h2 < 0) continue;
    const double h = std::sqrt(h2);
    span(row, c.x - h, c.x + h, color);
  }
}

void Canvas::line(Vec2 a, Vec2 b, double width_px, RGB color) {
  const Vec2 pa = toPixel(a), pb = toPixel(b);
  const Vec2 d = pb - pa;
  const double len = norm(d);
  if (len < 1e-9) return;
  const Vec2 nrm{-d.y / len * 0.5 * width_px, d.x / len * 0.5 * width_px};
  const Vec2 pts[4] = {pa + nrm, pb + nrm, pb - nrm, pa - nrm};
  fillPixelConvex(pts, 4, color);
}

}  // namespace langrrt
