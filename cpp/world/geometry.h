// Small 2D geometry kernel: poses, convex polygons, the tests the world and the renderer need.
// Everything is in metres and radians, world frame unless a name says otherwise.
#pragma once

#include <array>
#include <cmath>
#include <vector>

namespace langrrt {

constexpr double kPi = 3.14159265358979323846;

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
  Vec2 operator+(const Vec2& o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(const Vec2& o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double s) const { return {x * s, y * s}; }
  bool operator==(const Vec2& o) const { return x == o.x && y == o.y; }
};

inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }

/// Wraps an angle to (-pi, pi].
double wrapAngle(double a);

/// A rigid transform in the plane: rotate by theta, then translate by (x, y).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
  bool operator==(const Pose2& o) const { return x == o.x && y == o.y && theta == o.theta; }
  bool operator!=(const Pose2& o) const { return !(*this == o); }
  /// Maps a point from this pose's local frame into the parent frame.
  Vec2 apply(Vec2 p) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {x + c * p.x - s * p.y, y + s * p.x + c * p.y};
  }
  /// Maps a point from the parent frame into this pose's local frame.
  Vec2 inverseApply(Vec2 p) const {
    const double c = std::cos(theta), s = std::sin(theta);
    const double dx = p.x - x, dy = p.y - y;
    return {c * dx + s * dy, -s * dx + c * dy};
  }
  Pose2 compose(const Pose2& local) const {
    const Vec2 p = apply({local.x, local.y});
    return {p.x, p.y, wrapAngle(theta + local.theta)};
  }
  Pose2 inverse() const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {-(c * x + s * y), -(-s * x + c * y), wrapAngle(-theta)};
  }
};

struct AABB {
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;
  bool overlaps(const AABB& o, double margin = 0.0) const {
    return xmin - margin <= o.xmax && o.xmin - margin <= xmax && ymin - margin <= o.ymax &&
           o.ymin - margin <= ymax;
  }
  AABB merged(const AABB& o) const {
    return {std::min(xmin, o.xmin), std::min(ymin, o.ymin), std::max(xmax, o.xmax),
            std::max(ymax, o.ymax)};
  }
  AABB inflated(double m) const { return {xmin - m, ymin - m, xmax + m, ymax + m}; }
};

/// A convex polygon, vertices counter-clockwise.
using Polygon = std::vector<Vec2>;

Polygon transformed(const Polygon& local, const Pose2& pose);
AABB boundsOf(const Polygon& poly);
double signedArea(const Polygon& poly);
Vec2 centroid(const Polygon& poly);
bool isConvex(const Polygon& poly);
/// Returns the polygon with counter-clockwise winding.
Polygon counterClockwise(Polygon poly);
/// The rectangle with the given centre, size and orientation.
Polygon orientedBox(Vec2 centre, double length, double width, double theta);
/// The thick segment a-b as a rectangle.
Polygon thickSegment(Vec2 a, Vec2 b, double thickness);
/// Regular polygon approximating a circle of the given radius (for overlap tests).
Polygon regularPolygon(Vec2 centre, double radius, int sides, double phase = 0.0);
/// Polygon moved inwards by scaling about its centroid until its smallest extent shrinks by 2*d.
Polygon shrunk(const Polygon& poly, double d);

/// Separating-axis test; true when the interiors overlap by more than `tolerance`.
bool convexOverlap(const Polygon& a, const Polygon& b, double tolerance = 0.0);
/// Depth of overlap along the best separating axis (<= 0 when separated: minus the gap along it).
double overlapDepth(const Polygon& a, const Polygon& b);
bool pointInConvex(const Polygon& poly, Vec2 p);
/// Euclidean distance between two convex polygons (0 when they intersect).
double convexDistance(const Polygon& a, const Polygon& b);
double pointSegmentDistance(Vec2 p, Vec2 a, Vec2 b);
/// Width of the polygon's projection onto the unit direction `axis`.
double projectedWidth(const Polygon& poly, Vec2 axis);

}  // namespace langrrt
