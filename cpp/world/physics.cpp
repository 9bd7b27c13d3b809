// The contact dynamics of one move, in Box2D: the robot is a kinematic body that follows the
// move's path exactly, movable objects are dynamic bodies pushed by contact, what the robot holds
// is welded to it. A fresh b2World per move: Box2D keeps contact caches and warm-starting impulses
// between steps, so rebuilding from the state is what makes extension a pure function.
// Quasi-static: velocities are dropped when the move ends (the state has none), which with the
// damping below models objects sliding on a table with friction.
#include <box2d/box2d.h>

#include <cmath>

#include "world/world.h"

namespace langrrt {

namespace {

// A free body of the simulation: object `index`, or the lid of cup `index`.
struct FreeBody {
  int index;
  bool lid;
};

void freeBodies(const Map& map, const WorldState& s, std::vector<FreeBody>& out) {
  for (size_t i = 0; i < map.objects.size(); ++i) {
    const int idx = static_cast<int>(i);
    const ObjectState& o = s.objects[i];
    const bool held_obj = s.robot.holding == idx && !s.robot.holding_lid;
    const bool held_lid = s.robot.holding == idx && s.robot.holding_lid;
    if (o.inside < 0 && !held_obj && shapeInfo(map.objects[i].shape).pushable) out.push_back({idx, false});
    if (o.lid == Lid::Off && !held_lid) out.push_back({idx, true});
  }
}

}  // namespace

bool World::needsPhysics(const WorldState& s, const std::vector<Pose2>& path, const Pose2& held_rel) const {
  // The region the robot (and what it holds) sweeps; objects at rest outside it cannot be touched,
  // so an undisturbed move skips Box2D entirely (and gives the same result it would).
  AABB swept = boundsOf(robotParts(path.front(), s.robot.opening)[0]);
  const double held_r = s.robot.holding >= 0 ? shape_[s.robot.holding]->boundingRadius() : 0.0;
  for (const Pose2& p : path) {
    for (const Polygon& part : robotParts(p, s.robot.opening)) swept = swept.merged(boundsOf(part));
    if (s.robot.holding >= 0) {
      const Pose2 h = p.compose(held_rel);
      swept = swept.merged({h.x - held_r, h.y - held_r, h.x + held_r, h.y + held_r});
    }
  }
  std::vector<FreeBody> bodies;
  freeBodies(map_, s, bodies);
  for (const FreeBody& b : bodies) {
    const Pose2& p = b.lid ? s.objects[b.index].lid_pose : s.objects[b.index].pose;
    const double r = shape_[b.index]->boundingRadius();
    if (swept.overlaps({p.x - r, p.y - r, p.x + r, p.y + r}, 0.01)) return true;
  }
  return false;
}

bool World::simulateContacts(WorldState& s, const std::vector<Pose2>& path, const Pose2& held_rel,
                             Outcome* why) const {
  const PhysicsParams& pp = physicsParams();
  const float k = static_cast<float>(pp.box2d_scale);
  auto b2 = [k](Vec2 v) { return b2Vec2(static_cast<float>(v.x) * k, static_cast<float>(v.y) * k); };
  auto b2pos = [k](const Pose2& p) { return b2Vec2(static_cast<float>(p.x) * k, static_cast<float>(p.y) * k); };

  b2World world(b2Vec2(0.0f, 0.0f));
  world.SetAllowSleeping(false);

  // Static geometry: one body, a fixture per item.
  b2BodyDef ground_def;
  b2Body* ground = world.CreateBody(&ground_def);
  for (const auto& item : scene_.items()) {
    if (item.kind == StaticScene::Kind::Door && s.door_open) continue;
    b2Vec2 v[b2_maxPolygonVertices];
    const int n = static_cast<int>(std::min<size_t>(item.polygon.size(), b2_maxPolygonVertices));
    for (int i = 0; i < n; ++i) v[i] = b2(item.polygon[i]);
    b2PolygonShape shape;
    shape.Set(v, n);
    b2FixtureDef fd;
    fd.shape = &shape;
    fd.friction = static_cast<float>(pp.friction);
    ground->CreateFixture(&fd);
  }

  auto addShape = [&](b2Body* body, int index, bool dynamic) {
    const ObjectSpec& spec = map_.objects[index];
    b2FixtureDef fd;
    fd.density = dynamic ? static_cast<float>(pp.density) : 0.0f;
    fd.friction = static_cast<float>(pp.friction);
    fd.filter.groupIndex = static_cast<int16>(-(index + 1));  // a cup never collides with its own lid
    b2CircleShape circle;
    b2PolygonShape poly;
    if (shapeInfo(spec.shape).round) {
      circle.m_radius = static_cast<float>(footprintRadius(spec.shape, spec.size)) * k;
      fd.shape = &circle;
    } else {
      const Polygon& local = localFootprint(spec.shape, spec.size);
      b2Vec2 v[b2_maxPolygonVertices];
      const int n = static_cast<int>(local.size());
      for (int i = 0; i < n; ++i) v[i] = b2(local[i]);
      poly.Set(v, n);
      fd.shape = &poly;
    }
    body->CreateFixture(&fd);
  };

  // The robot: kinematic, three boxes.
  b2BodyDef robot_def;
  robot_def.type = b2_kinematicBody;
  robot_def.position = b2pos(path.front());
  robot_def.angle = static_cast<float>(path.front().theta);
  b2Body* robot = world.CreateBody(&robot_def);
  // Fingers holding a lid are above its cup: they pass over the cup rather than push it.
  const int16 robot_group =
      s.robot.holding >= 0 && s.robot.holding_lid ? static_cast<int16>(-(s.robot.holding + 1)) : 0;
  for (const PartBox& part : robotPartBoxes(s.robot.opening)) {
    b2PolygonShape box;
    box.SetAsBox(static_cast<float>(0.5 * part.length) * k, static_cast<float>(0.5 * part.width) * k,
                 b2(part.centre), 0.0f);
    b2FixtureDef fd;
    fd.shape = &box;
    fd.friction = static_cast<float>(pp.friction);
    fd.filter.groupIndex = robot_group;
    robot->CreateFixture(&fd);
  }

  // Movable objects and lids lying on the floor.
  std::vector<FreeBody> free;
  freeBodies(map_, s, free);
  std::vector<b2Body*> bodies;
  std::vector<b2Vec2> start_pos;
  std::vector<float> start_angle;
  for (const FreeBody& fb : free) {
    const Pose2& p = fb.lid ? s.objects[fb.index].lid_pose : s.objects[fb.index].pose;
    b2BodyDef bd;
    bd.type = b2_dynamicBody;
    bd.position = b2pos(p);
    bd.angle = static_cast<float>(p.theta);
    bd.linearDamping = static_cast<float>(pp.linear_damping);
    bd.angularDamping = static_cast<float>(pp.angular_damping);
    b2Body* body = world.CreateBody(&bd);
    addShape(body, fb.index, true);
    bodies.push_back(body);
    start_pos.push_back(bd.position);
    start_angle.push_back(bd.angle);
  }

  // What the robot holds: a dynamic body welded to it, so it pushes what it runs into.
  if (s.robot.holding >= 0) {
    const Pose2 hp = path.front().compose(held_rel);
    b2BodyDef bd;
    bd.type = b2_dynamicBody;
    bd.position = b2pos(hp);
    bd.angle = static_cast<float>(hp.theta);
    b2Body* held = world.CreateBody(&bd);
    addShape(held, s.robot.holding, true);
    b2WeldJointDef weld;
    weld.Initialize(robot, held, held->GetPosition());
    weld.collideConnected = false;
    world.CreateJoint(&weld);
  }

  const int n = static_cast<int>(path.size()) - 1;
  const float dt = static_cast<float>(pp.move_duration / n);
  for (int i = 1; i <= n; ++i) {
    const Pose2& a = path[i - 1];
    const Pose2& b = path[i];
    robot->SetTransform(b2pos(a), static_cast<float>(a.theta));
    robot->SetLinearVelocity(b2Vec2(static_cast<float>((b.x - a.x) / dt) * k,
                                    static_cast<float>((b.y - a.y) / dt) * k));
    robot->SetAngularVelocity(static_cast<float>(wrapAngle(b.theta - a.theta) / dt));
    world.Step(dt, pp.velocity_iterations, pp.position_iterations);
  }

  // Read back what moved; untouched bodies keep their exact double poses.
  for (size_t i = 0; i < free.size(); ++i) {
    const b2Vec2 q = bodies[i]->GetPosition();
    const float ang = bodies[i]->GetAngle();
    if (q == start_pos[i] && ang == start_angle[i]) continue;
    const FreeBody& fb = free[i];
    Pose2 p{static_cast<double>(q.x) / pp.box2d_scale, static_cast<double>(q.y) / pp.box2d_scale,
            wrapAngle(static_cast<double>(ang))};
    if (scene_.firstCollision(*core_[fb.index], p, s.door_open) >= 0) {
      if (why) *why = Outcome::ObjectBlocked;
      return false;
    }
    const ObjectSpec& spec = map_.objects[fb.index];
    if (outOfBounds(transformed(localFootprint(spec.shape, spec.size), p))) {
      if (why) *why = Outcome::OutOfBounds;
      return false;
    }
    (fb.lid ? s.objects[fb.index].lid_pose : s.objects[fb.index].pose) = p;
  }
  return true;
}

}  // namespace langrrt
