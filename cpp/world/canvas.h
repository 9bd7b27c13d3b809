// A minimal RGB rasteriser: convex polygons, discs and thick lines under an affine world-to-pixel
// map, point-sampled at pixel centres. Fast enough to render a 64x64 observation in microseconds.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "world/geometry.h"

namespace langrrt {

using RGB = std::array<uint8_t, 3>;

class Canvas {
 public:
  /// Draws into `pixels` (height x width x 3, row-major, not owned).
  Canvas(uint8_t* pixels, int width, int height);
  /// px = a*x + b*y + c, py = d*x + e*y + f (pixel units, y down).
  void setTransform(double a, double b, double c, double d, double e, double f);
  /// Pixels per world unit of the current transform.
  double scale() const { return std::hypot(a_, d_); }
  void clear(RGB color);
  void fillConvex(const Polygon& world, RGB color);
  void fillDisc(Vec2 centre, double radius, RGB color);
  /// A line of the given width in pixels.
  void line(Vec2 a, Vec2 b, double width_px, RGB color);
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  Vec2 toPixel(Vec2 p) const { return {a_ * p.x + b_ * p.y + c_, d_ * p.x + e_ * p.y + f_}; }
  void fillPixelConvex(const Vec2* pts, size_t n, RGB color);
  void span(int row, double xl, double xr, RGB color);

  uint8_t* pixels_;
  int width_, height_;
  double a_ = 1, b_ = 0, c_ = 0, d_ = 0, e_ = 1, f_ = 0;
};

}  // namespace langrrt
