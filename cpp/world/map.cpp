#include "world/map.h"

#include <cmath>
#include <set>
#include <sstream>

#include "world/errors.h"
#include "world/robot.h"

namespace langrrt {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw InputError(path + ": " + what);
}

std::string typeName(const Json& j) {
  if (j.is_number()) return "a number";
  return std::string("a ") + j.type_name();
}

const Json& field(const Json& obj, const char* key, const std::string& path) {
  if (!obj.is_object()) fail(path, "expected an object, got " + typeName(obj));
  auto it = obj.find(key);
  if (it == obj.end()) fail(path + "." + key, "missing field");
  return *it;
}

const Json* optionalField(const Json& obj, const char* key) {
  auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

double number(const Json& j, const std::string& path) {
  if (!j.is_number()) fail(path, "expected a number, got " + typeName(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "not a finite number");
  return v;
}

int integer(const Json& j, const std::string& path) {
  if (!j.is_number_integer()) fail(path, "expected an integer, got " + typeName(j));
  const auto v = j.get<long long>();
  if (v < 0 || v > 1000000) fail(path, "expected an integer in [0, 1000000]");
  return static_cast<int>(v);
}

bool boolean(const Json& j, const std::string& path) {
  if (!j.is_boolean()) fail(path, "expected true or false, got " + typeName(j));
  return j.get<bool>();
}

std::string string(const Json& j, const std::string& path) {
  if (!j.is_string()) fail(path, "expected a string, got " + typeName(j));
  return j.get<std::string>();
}

const Json& array(const Json& j, const std::string& path, size_t min_size, size_t max_size) {
  if (!j.is_array()) fail(path, "expected a list, got " + typeName(j));
  if (j.size() < min_size || j.size() > max_size) {
    std::ostringstream os;
    if (min_size == max_size)
      os << "expected " << min_size << " entries, got " << j.size();
    else
      os << "expected " << min_size << " to " << max_size << " entries, got " << j.size();
    fail(path, os.str());
  }
  return j;
}

Vec2 point(const Json& j, const std::string& path) {
  array(j, path, 2, 2);
  return {number(j[0], path + "[0]"), number(j[1], path + "[1]")};
}

Pose2 pose(const Json& j, const std::string& path) {
  array(j, path, 3, 3);
  return {number(j[0], path + "[0]"), number(j[1], path + "[1]"),
          wrapAngle(number(j[2], path + "[2]"))};
}

Json poseJson(const Pose2& p) { return Json::array({p.x, p.y, p.theta}); }
Json pointJson(const Vec2& p) { return Json::array({p.x, p.y}); }

Lid lid(const Json& j, const std::string& path) {
  if (j.is_null()) return Lid::None;
  const std::string s = string(j, path);
  if (s == "on") return Lid::On;
  if (s == "off") return Lid::Off;
  fail(path, "unknown lid state '" + s + "' (expected null, \"on\" or \"off\")");
}

std::string at(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

int holdingIndex(const Json& j, const Map& map, const std::string& path) {
  if (j.is_null()) return -1;
  const int id = integer(j, path);
  const int idx = map.indexOf(id);
  if (idx < 0) fail(path, "no object with id " + std::to_string(id));
  return idx;
}

RobotState robotState(const Json& r, const Map& map, const std::string& p) {
  RobotState robot;
  robot.pose = pose(field(r, "pose", p), p + ".pose");
  robot.opening = number(field(r, "opening", p), p + ".opening");
  robot.holding = holdingIndex(field(r, "holding", p), map, p + ".holding");
  if (const Json* hl = optionalField(r, "holding_lid")) robot.holding_lid = boolean(*hl, p + ".holding_lid");
  return robot;
}

// Checks the robot's and objects' dynamic fields for consistency with the map's objects.
void checkConsistency(const WorldState& s, const Map& map, const std::string& path,
                      const std::string& robot_path) {
  const RobotState& r = s.robot;
  if (r.opening < kMinOpening - 1e-9 || r.opening > kMaxOpening + 1e-9) {
    std::ostringstream os;
    os << "opening " << r.opening << " outside [" << kMinOpening << ", " << kMaxOpening << "]";
    fail(robot_path + ".opening", os.str());
  }
  if (r.holding >= 0) {
    const ObjectSpec& o = map.objects[r.holding];
    if (r.holding_lid) {
      if (o.shape != Shape::Cup || s.objects[r.holding].lid != Lid::Off)
        fail(robot_path + ".holding_lid", "the held lid must belong to a cup whose lid is off");
    } else if (!shapeInfo(o.shape).graspable) {
      fail(robot_path + ".holding", std::string("a ") + shapeName(o.shape) + " cannot be held");
    } else if (s.objects[r.holding].inside >= 0) {
      fail(robot_path + ".holding", "an object inside a cup cannot be held");
    }
  } else if (r.holding_lid) {
    fail(robot_path + ".holding_lid", "true while holding nothing");
  }
  for (size_t i = 0; i < map.objects.size(); ++i) {
    const ObjectSpec& o = map.objects[i];
    const ObjectState& os = s.objects[i];
    const std::string p = at(path, i);
    if (o.shape != Shape::Cup && os.lid != Lid::None)
      fail(p + ".lid", std::string("only a cup has a lid, this is a ") + shapeName(o.shape));
    if (os.inside >= 0) {
      const int c = os.inside;
      const ObjectSpec& cup = map.objects[c];
      if (c == static_cast<int>(i)) fail(p + ".inside", "an object cannot be inside itself");
      if (cup.shape != Shape::Cup)
        fail(p + ".inside", "object " + std::to_string(cup.id) + " is a " + shapeName(cup.shape) +
                                ", not a cup");
      if (cup.size != Size::Big || o.size != Size::Small || o.shape == Shape::Cup ||
          !shapeInfo(o.shape).graspable)
        fail(p + ".inside", "only a small graspable non-cup object fits inside a big cup");
      if (s.objects[c].inside >= 0) fail(p + ".inside", "the cup is itself inside a cup");
      for (size_t k = 0; k < i; ++k)
        if (s.objects[k].inside == c)
          fail(p + ".inside", "cup " + std::to_string(cup.id) + " already holds object " +
                                  std::to_string(map.objects[k].id));
    }
  }
}

}  // namespace

int Map::indexOf(int id) const {
  for (size_t i = 0; i < objects.size(); ++i)
    if (objects[i].id == id) return static_cast<int>(i);
  return -1;
}

const char* lidName(Lid l) {
  switch (l) {
    case Lid::On:
      return "on";
    case Lid::Off:
      return "off";
    default:
      return "none";
  }
}

Map parseMap(const Json& j, const std::string& path) {
  if (!j.is_object()) fail(path, "expected an object, got " + typeName(j));
  Map m;
  {
    const std::string p = path + ".bounds";
    const Json& b = array(field(j, "bounds", path), p, 4, 4);
    m.bounds = {number(b[0], p + "[0]"), number(b[1], p + "[1]"), number(b[2], p + "[2]"),
                number(b[3], p + "[3]")};
    if (!(m.bounds.xmin < m.bounds.xmax) || !(m.bounds.ymin < m.bounds.ymax))
      fail(p, "expected [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax");
    if (m.bounds.xmax - m.bounds.xmin > 100 || m.bounds.ymax - m.bounds.ymin > 100)
      fail(p, "the world may be at most 100 m a side");
  }
  // Static geometry may reach a little past the bounds (a wall's thickness), no farther: a point
  // far outside would reach Box2D and FCL as a degenerate shape.
  const auto near_bounds = [&m](const Vec2& q, const std::string& p) {
    constexpr double kMargin = 1.0;
    if (q.x < m.bounds.xmin - kMargin || q.x > m.bounds.xmax + kMargin || q.y < m.bounds.ymin - kMargin ||
        q.y > m.bounds.ymax + kMargin)
      fail(p, "lies more than 1 m outside the map bounds");
    return q;
  };
  {
    const std::string p = path + ".walls";
    const Json& walls = array(field(j, "walls", path), p, 0, 1000);
    for (size_t i = 0; i < walls.size(); ++i) {
      const std::string wp = at(p, i);
      Wall w;
      w.a = near_bounds(point(field(walls[i], "a", wp), wp + ".a"), wp + ".a");
      w.b = near_bounds(point(field(walls[i], "b", wp), wp + ".b"), wp + ".b");
      w.thickness = number(field(walls[i], "thickness", wp), wp + ".thickness");
      if (w.thickness <= 0 || w.thickness > 1) fail(wp + ".thickness", "expected a value in (0, 1]");
      if (norm(w.b - w.a) < 1e-6) fail(wp, "a and b coincide");
      m.walls.push_back(w);
    }
  }
  {
    const Json& d = field(j, "door", path);
    const std::string p = path + ".door";
    if (!d.is_null()) {
      Door door;
      door.a = near_bounds(point(field(d, "a", p), p + ".a"), p + ".a");
      door.b = near_bounds(point(field(d, "b", p), p + ".b"), p + ".b");
      door.button = near_bounds(point(field(d, "button", p), p + ".button"), p + ".button");
      if (const Json* t = optionalField(d, "thickness")) {
        door.thickness = number(*t, p + ".thickness");
        if (door.thickness <= 0 || door.thickness > 1)
          fail(p + ".thickness", "expected a value in (0, 1]");
      }
      door.open = boolean(field(d, "open", p), p + ".open");
      if (norm(door.b - door.a) < 1e-6) fail(p, "a and b coincide");
      m.door = door;
    }
  }
  {
    const std::string p = path + ".obstacles";
    const Json& obs = array(field(j, "obstacles", path), p, 0, 1000);
    for (size_t i = 0; i < obs.size(); ++i) {
      const std::string op = at(p, i) + ".polygon";
      const Json& poly = array(field(obs[i], "polygon", at(p, i)), op, 3, kMaxObstacleVertices);
      Polygon pg;
      for (size_t k = 0; k < poly.size(); ++k) pg.push_back(near_bounds(point(poly[k], at(op, k)), at(op, k)));
      if (!isConvex(pg)) fail(op, "the polygon is not convex");
      m.obstacles.push_back({counterClockwise(pg)});
    }
  }
  {
    const std::string p = path + ".objects";
    const Json& objs = array(field(j, "objects", path), p, 0, 64);
    std::set<int> ids;
    std::vector<int> inside_ids;
    for (size_t i = 0; i < objs.size(); ++i) {
      const std::string op = at(p, i);
      const Json& o = objs[i];
      ObjectSpec s;
      s.id = integer(field(o, "id", op), op + ".id");
      if (!ids.insert(s.id).second) fail(op + ".id", "duplicate id " + std::to_string(s.id));
      const std::string shape = string(field(o, "shape", op), op + ".shape");
      const auto sh = parseShape(shape);
      if (!sh) fail(op + ".shape", "unknown shape '" + shape + "' (expected one of " + shapeNames() + ")");
      s.shape = *sh;
      const std::string color = string(field(o, "color", op), op + ".color");
      const auto c = parseColor(color);
      if (!c) fail(op + ".color", "unknown colour '" + color + "' (expected one of " + colorNames() + ")");
      s.color = *c;
      const std::string size = string(field(o, "size", op), op + ".size");
      const auto z = parseSize(size);
      if (!z) fail(op + ".size", "unknown size '" + size + "' (expected big or small)");
      s.size = *z;
      s.pose = pose(field(o, "pose", op), op + ".pose");
      const Json& in = field(o, "inside", op);
      inside_ids.push_back(in.is_null() ? -1 : integer(in, op + ".inside"));
      s.lid = lid(field(o, "lid", op), op + ".lid");
      if (s.lid == Lid::Off) {
        s.lid_pose = pose(field(o, "lid_pose", op), op + ".lid_pose");
      } else {
        s.lid_pose = s.pose;
      }
      m.objects.push_back(s);
    }
    for (size_t i = 0; i < m.objects.size(); ++i) {
      if (inside_ids[i] < 0) continue;
      const int c = m.indexOf(inside_ids[i]);
      if (c < 0) fail(at(p, i) + ".inside", "no object with id " + std::to_string(inside_ids[i]));
      m.objects[i].inside = c;
      m.objects[i].pose = m.objects[c].pose;  // contents sit at the cup's centre
    }
  }
  m.robot = robotState(field(j, "robot", path), m, path + ".robot");
  checkConsistency(initialState(m), m, path + ".objects", path + ".robot");
  return m;
}

Json mapToJson(const Map& m) {
  Json j;
  j["bounds"] = Json::array({m.bounds.xmin, m.bounds.ymin, m.bounds.xmax, m.bounds.ymax});
  j["walls"] = Json::array();
  for (const Wall& w : m.walls)
    j["walls"].push_back({{"a", pointJson(w.a)}, {"b", pointJson(w.b)}, {"thickness", w.thickness}});
  if (m.door) {
    j["door"] = {{"a", pointJson(m.door->a)},
                 {"b", pointJson(m.door->b)},
                 {"button", pointJson(m.door->button)},
                 {"thickness", m.door->thickness},
                 {"open", m.door->open}};
  } else {
    j["door"] = nullptr;
  }
  j["obstacles"] = Json::array();
  for (const Obstacle& o : m.obstacles) {
    Json poly = Json::array();
    for (const Vec2& v : o.polygon) poly.push_back(pointJson(v));
    j["obstacles"].push_back({{"polygon", poly}});
  }
  j["objects"] = Json::array();
  for (const ObjectSpec& o : m.objects) {
    Json oj = {{"id", o.id},
               {"shape", shapeName(o.shape)},
               {"color", colorName(o.color)},
               {"size", sizeName(o.size)},
               {"pose", poseJson(o.pose)},
               {"inside", o.inside >= 0 ? Json(m.objects[o.inside].id) : Json(nullptr)},
               {"lid", o.lid == Lid::None ? Json(nullptr) : Json(lidName(o.lid))}};
    if (o.lid == Lid::Off) oj["lid_pose"] = poseJson(o.lid_pose);
    j["objects"].push_back(oj);
  }
  j["robot"] = {{"pose", poseJson(m.robot.pose)},
                {"opening", m.robot.opening},
                {"holding", m.robot.holding >= 0 ? Json(m.objects[m.robot.holding].id) : Json(nullptr)}};
  if (m.robot.holding_lid) j["robot"]["holding_lid"] = true;
  return j;
}

WorldState initialState(const Map& m) {
  WorldState s;
  s.robot = m.robot;
  s.door_open = m.door ? m.door->open : false;
  for (const ObjectSpec& o : m.objects) s.objects.push_back({o.pose, o.lid, o.lid_pose, o.inside});
  return s;
}

WorldState parseState(const Json& j, const Map& map, const std::string& path) {
  if (!j.is_object()) fail(path, "expected an object, got " + typeName(j));
  WorldState s;
  const std::string rp = path + ".robot";
  s.robot = robotState(field(j, "robot", path), map, rp);
  const std::string op = path + ".objects";
  const Json& objs = array(field(j, "objects", path), op, map.objects.size(), map.objects.size());
  s.objects.resize(map.objects.size());
  std::vector<bool> seen(map.objects.size(), false);
  for (size_t i = 0; i < objs.size(); ++i) {
    const std::string p = at(op, i);
    const int id = integer(field(objs[i], "id", p), p + ".id");
    const int idx = map.indexOf(id);
    if (idx < 0) fail(p + ".id", "no object with id " + std::to_string(id) + " in the map");
    if (seen[idx]) fail(p + ".id", "duplicate id " + std::to_string(id));
    seen[idx] = true;
    ObjectState& o = s.objects[idx];
    o.pose = pose(field(objs[i], "pose", p), p + ".pose");
    o.lid = Lid::None;
    if (const Json* l = optionalField(objs[i], "lid")) o.lid = lid(*l, p + ".lid");
    o.lid_pose = o.lid == Lid::Off ? pose(field(objs[i], "lid_pose", p), p + ".lid_pose") : o.pose;
    if (const Json* in = optionalField(objs[i], "inside")) {
      if (!in->is_null()) {
        const int cid = integer(*in, p + ".inside");
        o.inside = map.indexOf(cid);
        if (o.inside < 0) fail(p + ".inside", "no object with id " + std::to_string(cid));
      }
    }
  }
  const Json& d = field(j, "door_open", path);
  s.door_open = boolean(d, path + ".door_open");
  if (s.door_open && !map.door) fail(path + ".door_open", "true but the map has no door");
  checkConsistency(s, map, op, rp);
  for (size_t i = 0; i < s.objects.size(); ++i)
    if (s.objects[i].inside >= 0) s.objects[i].pose = s.objects[s.objects[i].inside].pose;
  return s;
}

Json stateToJson(const WorldState& s, const Map& map) {
  Json j;
  j["robot"] = {{"pose", poseJson(s.robot.pose)},
                {"opening", s.robot.opening},
                {"holding", s.robot.holding >= 0 ? Json(map.objects[s.robot.holding].id) : Json(nullptr)},
                {"holding_lid", s.robot.holding_lid}};
  j["objects"] = Json::array();
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const ObjectState& o = s.objects[i];
    Json oj = {{"id", map.objects[i].id},
               {"pose", poseJson(o.pose)},
               {"lid", o.lid == Lid::None ? Json(nullptr) : Json(lidName(o.lid))},
               {"inside", o.inside >= 0 ? Json(map.objects[o.inside].id) : Json(nullptr)}};
    if (o.lid == Lid::Off) oj["lid_pose"] = poseJson(o.lid_pose);
    j["objects"].push_back(oj);
  }
  j["door_open"] = s.door_open;
  return j;
}

}  // namespace langrrt
