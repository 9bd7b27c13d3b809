// A map (the static description of a world plus its initial state) and a world state (everything
// that changes), with their validated JSON forms (DESIGN §4).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "world/geometry.h"
#include "world/shapes.h"

namespace langrrt {

using Json = nlohmann::json;

constexpr double kDefaultDoorThickness = 0.1;  ///< door thickness when the map gives none
constexpr double kButtonSize = 0.1;            ///< side of the square push button (m)
constexpr int kMaxObstacleVertices = 8;        ///< Box2D's polygon limit

enum class Lid { None, On, Off };

struct Wall {
  Vec2 a, b;
  double thickness = 0.1;
};

struct Door {
  Vec2 a, b;                  ///< the door spans a gap from a to b
  Vec2 button;                ///< centre of the push button that opens it
  double thickness = kDefaultDoorThickness;
  bool open = false;          ///< initial state
};

struct Obstacle {
  Polygon polygon;  ///< convex, counter-clockwise, world frame
};

struct ObjectSpec {
  int id = 0;
  Shape shape = Shape::Block;
  Color color = Color::Red;
  Size size = Size::Small;
  Pose2 pose;        ///< initial pose
  int inside = -1;   ///< index (not id) of the cup holding it, -1 if none
  Lid lid = Lid::None;
  Pose2 lid_pose;    ///< where the lid lies when it is off
};

struct RobotState {
  Pose2 pose;
  double opening = 0.34;
  int holding = -1;          ///< index of the held object (or of the cup whose lid is held), -1
  bool holding_lid = false;  ///< true when the held thing is the lid of cup `holding`
  bool operator==(const RobotState& o) const {
    return pose == o.pose && opening == o.opening && holding == o.holding &&
           holding_lid == o.holding_lid;
  }
};

struct ObjectState {
  Pose2 pose;
  Lid lid = Lid::None;
  Pose2 lid_pose;  ///< meaningful when lid == Off
  int inside = -1;  ///< index of the containing cup, -1 if none
  bool operator==(const ObjectState& o) const {
    return pose == o.pose && lid == o.lid && lid_pose == o.lid_pose && inside == o.inside;
  }
};

/// Everything dynamic. Objects are indexed as in the map.
struct WorldState {
  RobotState robot;
  std::vector<ObjectState> objects;
  bool door_open = false;
  bool operator==(const WorldState& o) const {
    return robot == o.robot && objects == o.objects && door_open == o.door_open;
  }
  bool operator!=(const WorldState& o) const { return !(*this == o); }
};

struct Map {
  AABB bounds;
  std::vector<Wall> walls;
  std::optional<Door> door;
  std::vector<Obstacle> obstacles;
  std::vector<ObjectSpec> objects;
  RobotState robot;  ///< initial robot state
  /// Index of the object with this id, or -1.
  int indexOf(int id) const;
};

/// Parses and validates the structure of a map ("map" field of an episode). `path` prefixes every
/// error message. Geometric checks (overlaps) are done by World, which knows the collision shapes.
Map parseMap(const Json& j, const std::string& path = "map");
Json mapToJson(const Map& map);

/// The map's initial state.
WorldState initialState(const Map& map);

/// Parses a state against its map (ids must be exactly the map's).
WorldState parseState(const Json& j, const Map& map, const std::string& path = "state");
Json stateToJson(const WorldState& state, const Map& map);

const char* lidName(Lid l);

}  // namespace langrrt
