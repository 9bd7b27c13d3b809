#include "world/world.h"

#include <cmath>
#include <sstream>

#include "world/errors.h"

namespace langrrt {

namespace {

// Two map objects may touch but not overlap deeper than this (m).
constexpr double kObjectOverlapTolerance = 0.005;
// An object may touch static geometry but not overlap it deeper than this (m).
constexpr double kStaticOverlapTolerance = 1e-4;
// The same for states, which may come from the physics (Box2D's contact slop, a pushed object
// squeezed against another): a penetration the physics can produce is no malformed input.
constexpr double kStateObjectTolerance = 0.05;
constexpr double kStateStaticTolerance = 0.01;

std::string at(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

std::shared_ptr<const CollisionShape> shapeFor(Shape s, Size z, double shrink) {
  if (shapeInfo(s).round) return CollisionShape::disc(std::max(0.01, footprintRadius(s, z) - shrink));
  const Polygon& p = localFootprint(s, z);
  return CollisionShape::convex(shrink > 0 ? shrunk(p, shrink) : p);
}

}  // namespace

namespace {
PhysicsParams& mutablePhysicsParams() {
  static PhysicsParams params;
  return params;
}
}  // namespace

const PhysicsParams& physicsParams() { return mutablePhysicsParams(); }
void setPhysicsParams(const PhysicsParams& p) { mutablePhysicsParams() = p; }

World::World(Map map) : map_(std::move(map)), scene_(map_) {
  // (validated at the end, with the map tolerances)
  palm_ = CollisionShape::box(kPalmDepth, kPalmWidth);
  finger_ = CollisionShape::box(kFingerLength, kFingerThickness);
  const double tol = physicsParams().penetration_tolerance;
  for (const ObjectSpec& o : map_.objects) {
    shape_.push_back(shapeFor(o.shape, o.size, 0.0));
    core_.push_back(shapeFor(o.shape, o.size, tol));
  }
  validateGeometry(initialState(), "map.objects", "map.robot", kObjectOverlapTolerance, kStaticOverlapTolerance);
}

World World::fromJson(const Json& j, const std::string& path) { return World(parseMap(j, path)); }

WorldState World::parseState(const Json& j, const std::string& path) const {
  WorldState s = langrrt::parseState(j, map_, path);
  // A state may come from the physics: Box2D lets pushed bodies sink into each other and into
  // walls by a few millimetres, so states get those tolerances where maps get none.
  validateGeometry(s, path + ".objects", path + ".robot", kStateObjectTolerance, kStateStaticTolerance);
  return s;
}

Polygon World::footprint(const WorldState& s, int i, bool lid) const {
  const ObjectSpec& o = map_.objects[i];
  return transformed(localFootprint(o.shape, o.size), lid ? s.objects[i].lid_pose : s.objects[i].pose);
}

bool World::outOfBounds(const Polygon& p) const {
  const AABB b = boundsOf(p);
  return b.xmin < map_.bounds.xmin || b.ymin < map_.bounds.ymin || b.xmax > map_.bounds.xmax ||
         b.ymax > map_.bounds.ymax;
}

bool World::robotBlocked(const Pose2& pose, double opening, bool door_open) const {
  const auto boxes = robotPartBoxes(opening);
  for (size_t i = 0; i < 3; ++i) {
    const Pose2 part = pose.compose({boxes[i].centre.x, boxes[i].centre.y, 0.0});
    const CollisionShape& shape = i == 0 ? *palm_ : *finger_;
    if (scene_.firstCollision(shape, part, door_open) >= 0) return true;
  }
  for (const Polygon& p : robotParts(pose, opening))
    if (outOfBounds(p)) return true;
  return false;
}

bool World::blockedAt(const WorldState& s, const Pose2& pose, const Pose2& held_rel, Outcome* why) const {
  auto blocked = [why](Outcome o) {
    if (why) *why = o;
    return true;
  };
  if (robotBlocked(pose, s.robot.opening, s.door_open)) return blocked(Outcome::RobotBlocked);
  if (s.robot.holding >= 0) {
    const Pose2 hp = pose.compose(held_rel);
    if (scene_.firstCollision(heldShape(s, false), hp, s.door_open) >= 0) return blocked(Outcome::HeldBlocked);
    const int hi = s.robot.holding;
    if (outOfBounds(transformed(localFootprint(map_.objects[hi].shape, map_.objects[hi].size), hp)))
      return blocked(Outcome::OutOfBounds);
  }
  return false;
}

bool World::poseBlocked(const WorldState& s, const Pose2& pose, Outcome* why) const {
  const Pose2 held_rel = s.robot.holding >= 0 ? s.robot.pose.inverse().compose(heldPose(s)) : Pose2{};
  return blockedAt(s, pose, held_rel, why);
}

Pose2 World::heldPose(const WorldState& s) const {
  const ObjectState& o = s.objects[s.robot.holding];
  return s.robot.holding_lid ? o.lid_pose : o.pose;
}

const CollisionShape& World::heldShape(const WorldState& s, bool core) const {
  return core ? *core_[s.robot.holding] : *shape_[s.robot.holding];
}

void World::validateGeometry(const WorldState& s, const std::string& op, const std::string& rp, double object_tol,
                             double static_tol) const {
  // Every free body (an object not inside a cup, a lid that is off) against bounds and statics.
  struct Body {
    int index;
    bool lid;
  };
  std::vector<Body> bodies;
  for (size_t i = 0; i < map_.objects.size(); ++i) {
    if (s.objects[i].inside < 0) bodies.push_back({static_cast<int>(i), false});
    if (s.objects[i].lid == Lid::Off) bodies.push_back({static_cast<int>(i), true});
  }
  const auto& items = scene_.items();
  for (const Body& b : bodies) {
    const std::string name = at(op, b.index) + (b.lid ? ".lid_pose" : "");
    const Polygon fp = footprint(s, b.index, b.lid);
    if (outOfBounds(fp)) throw InputError(name + ": object lies (partly) outside the map bounds");
    for (size_t k = 0; k < items.size(); ++k) {
      const auto& it = items[k];
      if (it.kind == StaticScene::Kind::Landmark && it.index == b.index && !b.lid) continue;
      if (it.kind == StaticScene::Kind::Door && s.door_open) continue;
      if (!it.box.overlaps(boundsOf(fp))) continue;
      if (overlapDepth(fp, it.polygon) > static_tol)
        throw InputError(name + ": object overlaps map." + scene_.describe(static_cast<int>(k)));
    }
  }
  for (size_t a = 0; a < bodies.size(); ++a)
    for (size_t b = a + 1; b < bodies.size(); ++b) {
      const Body &x = bodies[a], &y = bodies[b];
      if (x.index == y.index) continue;  // a cup and its own lid
      if (s.robot.holding >= 0 && ((x.index == s.robot.holding && x.lid == s.robot.holding_lid) ||
                                   (y.index == s.robot.holding && y.lid == s.robot.holding_lid)))
        continue;  // what is held may still overlap the cup it was just taken from
      const Polygon fx = footprint(s, x.index, x.lid), fy = footprint(s, y.index, y.lid);
      if (!boundsOf(fx).overlaps(boundsOf(fy))) continue;
      if (overlapDepth(fx, fy) > object_tol)
        throw InputError(at(op, y.index) + (y.lid ? ".lid_pose" : "") + ": object overlaps " +
                         at(op, x.index) + (x.lid ? " (its lid)" : ""));
    }
  const auto parts = robotParts(s.robot.pose, s.robot.opening);
  for (const Polygon& p : parts)
    if (outOfBounds(p)) throw InputError(rp + ".pose: the robot lies (partly) outside the map bounds");
  for (const Polygon& p : parts)
    for (size_t k = 0; k < items.size(); ++k) {
      const auto& it = items[k];
      if (it.kind == StaticScene::Kind::Door && s.door_open) continue;
      if (overlapDepth(p, it.polygon) > kStaticOverlapTolerance)
        throw InputError(rp + ".pose: the robot overlaps map." + scene_.describe(static_cast<int>(k)));
    }
}

bool World::openGripper(WorldState& s) const {
  if (s.robot.opening < kMaxOpening && robotBlocked(s.robot.pose, kMaxOpening, s.door_open))
    return false;
  s.robot.opening = kMaxOpening;
  s.robot.holding = -1;
  s.robot.holding_lid = false;
  return true;
}

bool World::closeGripper(WorldState& s) const {
  if (s.robot.holding >= 0) return true;  // already holding: nothing to do
  const Pose2& pose = s.robot.pose;
  const Polygon region = graspRegion(pose, s.robot.opening);
  const Vec2 across{-std::sin(pose.theta), std::cos(pose.theta)};
  int best = -1;
  bool best_lid = false;
  double best_width = 0.0, best_dist = 1e300;
  auto consider = [&](int thing, bool lid, const Polygon& fp, Vec2 centre) {
    if (!pointInConvex(region, centre)) return;
    const double width = projectedWidth(fp, across);
    if (width + 2 * kGraspClearance > s.robot.opening) return;  // does not fit between the fingers
    const double d = norm(centre - Vec2{pose.x, pose.y});
    if (d < best_dist) {
      best = thing;
      best_lid = lid;
      best_width = width;
      best_dist = d;
    }
  };
  for (size_t i = 0; i < map_.objects.size(); ++i) {
    const ObjectSpec& spec = map_.objects[i];
    const ObjectState& o = s.objects[i];
    if (o.inside >= 0 || !shapeInfo(spec.shape).graspable) continue;
    const int idx = static_cast<int>(i);
    const Vec2 c{o.pose.x, o.pose.y};
    if (spec.shape == Shape::Cup) {
      if (o.lid == Lid::On) {  // the lid sits on top: that is what the fingers close on
        consider(idx, true, footprint(s, idx), c);
        continue;
      }
      if (o.lid == Lid::Off) consider(idx, true, footprint(s, idx, true), {o.lid_pose.x, o.lid_pose.y});
      int content = -1;
      for (size_t k = 0; k < s.objects.size(); ++k)
        if (s.objects[k].inside == idx) content = static_cast<int>(k);
      if (content >= 0) {  // an open cup: the fingers take out what is inside
        consider(content, false, footprint(s, content), c);
        continue;
      }
    }
    consider(idx, false, footprint(s, idx), c);
  }
  if (best < 0) {
    if (robotBlocked(pose, kMinOpening, s.door_open)) return false;
    s.robot.opening = kMinOpening;
    return true;
  }
  const double opening = std::max(kMinOpening, best_width + 2 * kGraspClearance);
  if (robotBlocked(pose, opening, s.door_open)) return false;
  s.robot.opening = opening;
  s.robot.holding = best;
  s.robot.holding_lid = best_lid;
  ObjectState& o = s.objects[best];
  if (best_lid && o.lid == Lid::On) {  // lifting the lid off its cup
    o.lid = Lid::Off;
    o.lid_pose = o.pose;
  }
  if (!best_lid && o.inside >= 0) o.inside = -1;  // taken out of its cup
  return true;
}

std::optional<WorldState> World::extend(const WorldState& state, const Move& move, Outcome* why) const {
  if (!std::isfinite(move.forward) || !std::isfinite(move.lateral) || !std::isfinite(move.turn))
    throw InputError("move: not a finite number");
  if (std::hypot(move.forward, move.lateral) > kMaxStep * (1 + 1e-9)) {
    std::ostringstream os;
    os << "move: translation " << std::hypot(move.forward, move.lateral) << " m exceeds the step size "
       << kMaxStep << " m";
    throw InputError(os.str());
  }
  if (std::abs(move.turn) > kMaxTurn * (1 + 1e-9)) {
    std::ostringstream os;
    os << "move: turn " << move.turn << " rad exceeds " << kMaxTurn << " rad";
    throw InputError(os.str());
  }
  if (state.objects.size() != map_.objects.size())
    throw InputError("state: has " + std::to_string(state.objects.size()) + " objects, the map " +
                     std::to_string(map_.objects.size()));
  auto invalid = [&](Outcome o) {
    if (why) *why = o;
    return std::nullopt;
  };
  WorldState s = state;
  if (move.gripper == Gripper::Open && !openGripper(s)) return invalid(Outcome::RobotBlocked);
  if (move.gripper == Gripper::Close && !closeGripper(s)) return invalid(Outcome::RobotBlocked);

  const PhysicsParams& pp = physicsParams();
  const Pose2 start = s.robot.pose;
  const double c = std::cos(start.theta), sn = std::sin(start.theta);
  const double dx = c * move.forward - sn * move.lateral, dy = sn * move.forward + c * move.lateral;
  const int n = pp.substeps;
  std::vector<Pose2> path(static_cast<size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    path[k] = {start.x + t * dx, start.y + t * dy, wrapAngle(start.theta + t * move.turn)};
  }
  path[0] = start;
  const bool holding = s.robot.holding >= 0;
  const Pose2 held_rel = holding ? start.inverse().compose(heldPose(s)) : Pose2{};
  const bool moves = move.forward != 0.0 || move.lateral != 0.0 || move.turn != 0.0;
  bool pressed = false;
  const Door* door = map_.door ? &*map_.door : nullptr;
  const Polygon button =
      door ? orientedBox(door->button, kButtonSize, kButtonSize, 0.0) : Polygon{};
  for (int k = moves ? 1 : n; k <= n; ++k) {
    Outcome blocked = Outcome::Ok;
    if (blockedAt(s, path[k], held_rel, &blocked)) return invalid(blocked);
    if (door && !s.door_open && !pressed) {
      // Pressed by a finger or the palm coming within reach of it, or by closing around it.
      for (const Polygon& part : robotParts(path[k], s.robot.opening))
        if (convexDistance(part, button) <= pp.button_press_distance) pressed = true;
      if (convexOverlap(graspRegion(path[k], s.robot.opening), button)) pressed = true;
    }
  }
  if (needsPhysics(s, path, held_rel) && !simulateContacts(s, path, held_rel, why))
    return std::nullopt;
  s.robot.pose = path[n];
  if (holding) {
    ObjectState& h = s.objects[s.robot.holding];
    (s.robot.holding_lid ? h.lid_pose : h.pose) = path[n].compose(held_rel);
  }
  for (ObjectState& o : s.objects) {
    if (o.inside >= 0) o.pose = s.objects[o.inside].pose;
    if (o.lid != Lid::Off) o.lid_pose = o.pose;  // canonical: a lid that is not off is where its cup is
  }
  if (pressed) s.door_open = true;
  if (why) *why = Outcome::Ok;
  return s;
}

}  // namespace langrrt
