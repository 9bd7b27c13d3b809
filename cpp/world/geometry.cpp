#include "world/geometry.h"

#include <algorithm>
#include <limits>

namespace langrrt {

double wrapAngle(double a) {
  if (a > -kPi && a <= kPi) return a;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

Polygon transformed(const Polygon& local, const Pose2& pose) {
  Polygon out;
  out.reserve(local.size());
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  for (const Vec2& p : local) out.push_back({pose.x + c * p.x - s * p.y, pose.y + s * p.x + c * p.y});
  return out;
}

AABB boundsOf(const Polygon& poly) {
  AABB b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
         -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const Vec2& p : poly) {
    b.xmin = std::min(b.xmin, p.x);
    b.ymin = std::min(b.ymin, p.y);
    b.xmax = std::max(b.xmax, p.x);
    b.ymax = std::max(b.ymax, p.y);
  }
  return b;
}

double signedArea(const Polygon& poly) {
  double a = 0.0;
  for (size_t i = 0, n = poly.size(); i < n; ++i) a += cross(poly[i], poly[(i + 1) % n]);
  return 0.5 * a;
}

Vec2 centroid(const Polygon& poly) {
  const double area = signedArea(poly);
  if (std::abs(area) < 1e-12) {
    Vec2 c;
    for (const Vec2& p : poly) c = c + p;
    return c * (1.0 / static_cast<double>(poly.size()));
  }
  double cx = 0.0, cy = 0.0;
  for (size_t i = 0, n = poly.size(); i < n; ++i) {
    const Vec2 &p = poly[i], &q = poly[(i + 1) % n];
    const double w = cross(p, q);
    cx += (p.x + q.x) * w;
    cy += (p.y + q.y) * w;
  }
  return {cx / (6.0 * area), cy / (6.0 * area)};
}

bool isConvex(const Polygon& poly) {
  const size_t n = poly.size();
  if (n < 3) return false;
  int sign = 0;
  for (size_t i = 0; i < n; ++i) {
    const double c = cross(poly[(i + 1) % n] - poly[i], poly[(i + 2) % n] - poly[(i + 1) % n]);
    if (std::abs(c) < 1e-12) continue;
    const int s = c > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return false;
    sign = s;
  }
  return sign != 0;
}

Polygon counterClockwise(Polygon poly) {
  if (signedArea(poly) < 0) std::reverse(poly.begin(), poly.end());
  return poly;
}

Polygon orientedBox(Vec2 c, double length, double width, double theta) {
  const double hl = 0.5 * length, hw = 0.5 * width;
  return transformed({{-hl, -hw}, {hl, -hw}, {hl, hw}, {-hl, hw}}, Pose2{c.x, c.y, theta});
}

Polygon thickSegment(Vec2 a, Vec2 b, double thickness) {
  const Vec2 d = b - a;
  const double len = norm(d);
  return orientedBox((a + b) * 0.5, len, thickness, std::atan2(d.y, d.x));
}

Polygon regularPolygon(Vec2 c, double r, int sides, double phase) {
  Polygon out;
  out.reserve(static_cast<size_t>(sides));
  for (int i = 0; i < sides; ++i) {
    const double a = phase + 2.0 * kPi * i / sides;
    out.push_back({c.x + r * std::cos(a), c.y + r * std::sin(a)});
  }
  return out;
}

Polygon shrunk(const Polygon& poly, double d) {
  const Vec2 c = centroid(poly);
  const AABB b = boundsOf(poly);
  const double extent = std::min(b.xmax - b.xmin, b.ymax - b.ymin);
  const double s = extent > 2.0 * d ? (extent - 2.0 * d) / extent : 0.01;
  Polygon out;
  out.reserve(poly.size());
  for (const Vec2& p : poly) out.push_back(c + (p - c) * s);
  return out;
}

namespace {
// Smallest overlap of the projections over the edge normals of `a` (negative: a gap).
double minOverlapOnAxesOf(const Polygon& a, const Polygon& b) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0, n = a.size(); i < n; ++i) {
    const Vec2 e = a[(i + 1) % n] - a[i];
    const double len = norm(e);
    if (len < 1e-12) continue;
    const Vec2 axis{e.y / len, -e.x / len};
    double amin = std::numeric_limits<double>::infinity(), amax = -amin;
    double bmin = amin, bmax = -amin;
    for (const Vec2& p : a) {
      const double t = dot(p, axis);
      amin = std::min(amin, t);
      amax = std::max(amax, t);
    }
    for (const Vec2& p : b) {
      const double t = dot(p, axis);
      bmin = std::min(bmin, t);
      bmax = std::max(bmax, t);
    }
    best = std::min(best, std::min(amax, bmax) - std::max(amin, bmin));
  }
  return best;
}
}  // namespace

double overlapDepth(const Polygon& a, const Polygon& b) {
  return std::min(minOverlapOnAxesOf(a, b), minOverlapOnAxesOf(b, a));
}

bool convexOverlap(const Polygon& a, const Polygon& b, double tolerance) {
  return overlapDepth(a, b) > tolerance;
}

bool pointInConvex(const Polygon& poly, Vec2 p) {
  for (size_t i = 0, n = poly.size(); i < n; ++i)
    if (cross(poly[(i + 1) % n] - poly[i], p - poly[i]) < 0) return false;
  return true;
}

double pointSegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 d = b - a;
  const double l2 = dot(d, d);
  double t = l2 > 0 ? dot(p - a, d) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return norm(p - (a + d * t));
}

double convexDistance(const Polygon& a, const Polygon& b) {
  if (overlapDepth(a, b) >= 0.0) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t j = 0; j < b.size(); ++j) {
      best = std::min(best, pointSegmentDistance(a[i], b[j], b[(j + 1) % b.size()]));
      best = std::min(best, pointSegmentDistance(b[j], a[i], a[(i + 1) % a.size()]));
    }
  return best;
}

double projectedWidth(const Polygon& poly, Vec2 axis) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Vec2& p : poly) {
    const double t = dot(p, axis);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  return hi - lo;
}

}  // namespace langrrt
