#include "world/collision.h"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>

namespace langrrt {

namespace {

// Prism height; anything non-zero works since every prism spans the same z range.
constexpr double kPrismHeight = 1.0;

std::shared_ptr<fcl::CollisionGeometryd> prism(const Polygon& poly) {
  const int n = static_cast<int>(poly.size());
  auto verts = std::make_shared<std::vector<fcl::Vector3d>>();
  for (const Vec2& p : poly) verts->emplace_back(p.x, p.y, -0.5 * kPrismHeight);
  for (const Vec2& p : poly) verts->emplace_back(p.x, p.y, 0.5 * kPrismHeight);
  auto faces = std::make_shared<std::vector<int>>();
  faces->push_back(n);  // top, counter-clockwise seen from +z
  for (int i = 0; i < n; ++i) faces->push_back(n + i);
  faces->push_back(n);  // bottom, reversed
  for (int i = n - 1; i >= 0; --i) faces->push_back(i);
  for (int i = 0; i < n; ++i) {  // sides
    const int k = (i + 1) % n;
    faces->insert(faces->end(), {4, i, k, n + k, n + i});
  }
  auto g = std::make_shared<fcl::Convexd>(verts, n + 2, faces);
  g->computeLocalAABB();
  return g;
}

fcl::Transform3d planarTransform(const Pose2& p) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.translation() = fcl::Vector3d(p.x, p.y, 0.0);
  tf.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return tf;
}

}  // namespace

struct CollisionShape::Impl {
  std::shared_ptr<fcl::CollisionGeometryd> geometry;
};

CollisionShape::CollisionShape(std::unique_ptr<Impl> impl, double radius)
    : impl_(std::move(impl)), radius_(radius) {}
CollisionShape::~CollisionShape() = default;

std::shared_ptr<const CollisionShape> CollisionShape::box(double length, double width) {
  auto impl = std::make_unique<Impl>();
  impl->geometry = std::make_shared<fcl::Boxd>(length, width, kPrismHeight);
  impl->geometry->computeLocalAABB();
  return std::shared_ptr<const CollisionShape>(
      new CollisionShape(std::move(impl), 0.5 * std::hypot(length, width)));
}

std::shared_ptr<const CollisionShape> CollisionShape::convex(const Polygon& local) {
  auto impl = std::make_unique<Impl>();
  impl->geometry = prism(local);
  double r = 0.0;
  for (const Vec2& v : local) r = std::max(r, norm(v));
  return std::shared_ptr<const CollisionShape>(new CollisionShape(std::move(impl), r));
}

std::shared_ptr<const CollisionShape> CollisionShape::disc(double radius) {
  auto impl = std::make_unique<Impl>();
  impl->geometry = std::make_shared<fcl::Cylinderd>(radius, kPrismHeight);
  impl->geometry->computeLocalAABB();
  return std::shared_ptr<const CollisionShape>(new CollisionShape(std::move(impl), radius));
}

struct StaticScene::Impl {
  std::vector<std::shared_ptr<fcl::CollisionGeometryd>> geometry;  ///< one per item, world frame
};

StaticScene::StaticScene(const Map& map) : impl_(std::make_unique<Impl>()) {
  for (size_t i = 0; i < map.walls.size(); ++i) {
    const Wall& w = map.walls[i];
    items_.push_back({Kind::Wall, static_cast<int>(i), thickSegment(w.a, w.b, w.thickness), {}});
  }
  for (size_t i = 0; i < map.obstacles.size(); ++i)
    items_.push_back({Kind::Obstacle, static_cast<int>(i), map.obstacles[i].polygon, {}});
  if (map.door) {
    items_.push_back({Kind::Door, 0, thickSegment(map.door->a, map.door->b, map.door->thickness), {}});
    items_.push_back(
        {Kind::Button, 0, orientedBox(map.door->button, kButtonSize, kButtonSize, 0.0), {}});
  }
  for (size_t i = 0; i < map.objects.size(); ++i) {
    const ObjectSpec& o = map.objects[i];
    if (!shapeInfo(o.shape).fixed) continue;
    items_.push_back({Kind::Landmark, static_cast<int>(i),
                      transformed(localFootprint(o.shape, o.size), o.pose), {}});
  }
  for (Item& it : items_) {
    it.polygon = counterClockwise(it.polygon);
    it.box = boundsOf(it.polygon);
    impl_->geometry.push_back(prism(it.polygon));
  }
}

StaticScene::~StaticScene() = default;
StaticScene::StaticScene(StaticScene&&) noexcept = default;

int StaticScene::firstCollision(const CollisionShape& shape, const Pose2& pose, bool door_open) const {
  const double r = shape.boundingRadius();
  const AABB q{pose.x - r, pose.y - r, pose.x + r, pose.y + r};
  bool have_tf = false;
  fcl::Transform3d tf;
  static const fcl::Transform3d identity = fcl::Transform3d::Identity();
  for (size_t i = 0; i < items_.size(); ++i) {
    const Item& it = items_[i];
    if (door_open && it.kind == Kind::Door) continue;
    if (!it.box.overlaps(q)) continue;
    if (!have_tf) {
      tf = planarTransform(pose);
      have_tf = true;
    }
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    if (fcl::collide(shape.impl().geometry.get(), tf, impl_->geometry[i].get(), identity, request,
                     result) > 0)
      return static_cast<int>(i);
  }
  return -1;
}

std::string StaticScene::describe(int item) const {
  const Item& it = items_.at(item);
  switch (it.kind) {
    case Kind::Wall:
      return "walls[" + std::to_string(it.index) + "]";
    case Kind::Obstacle:
      return "obstacles[" + std::to_string(it.index) + "]";
    case Kind::Door:
      return "door";
    case Kind::Button:
      return "door.button";
    case Kind::Landmark:
      return "objects[" + std::to_string(it.index) + "]";
  }
  return "?";
}

}  // namespace langrrt
