// Static geometry checked with FCL: walls, obstacles, the closed door, the door's button and the
// fixed landmarks (houses). The planar world is extruded into unit-height prisms so FCL's 3D
// narrow phase answers planar questions.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "world/geometry.h"
#include "world/map.h"

namespace langrrt {

/// A query shape in its own frame (a box, a convex polygon or a disc), built once and posed per
/// query.
class CollisionShape {
 public:
  static std::shared_ptr<const CollisionShape> box(double length, double width);
  static std::shared_ptr<const CollisionShape> convex(const Polygon& local);
  static std::shared_ptr<const CollisionShape> disc(double radius);
  ~CollisionShape();
  double boundingRadius() const { return radius_; }
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  CollisionShape(std::unique_ptr<Impl> impl, double radius);
  std::unique_ptr<Impl> impl_;
  double radius_;
};

class StaticScene {
 public:
  enum class Kind { Wall, Obstacle, Door, Button, Landmark };
  /// One piece of static geometry.
  struct Item {
    Kind kind;       ///< what it is
    int index;       ///< index in the map's list of that kind (objects for landmarks)
    Polygon polygon; ///< world-frame footprint
    AABB box;        ///< its bounds, for the cheap prefilter
  };

  explicit StaticScene(const Map& map);
  ~StaticScene();
  StaticScene(StaticScene&&) noexcept;

  /// Index of the first item `shape` at `pose` overlaps (the door only while closed), or -1.
  int firstCollision(const CollisionShape& shape, const Pose2& pose, bool door_open) const;
  const std::vector<Item>& items() const { return items_; }
  /// The map field an item came from, e.g. "walls[2]".
  std::string describe(int item) const;

 private:
  struct Impl;
  std::vector<Item> items_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace langrrt
