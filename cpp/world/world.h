// The world: a validated map, its static collision scene, and the deterministic extension of a
// state by a move (DESIGN §2). Stateless between calls: every extension builds what it needs from
// the state it is given, so extend(s, m) is a pure function, bit for bit.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "world/collision.h"
#include "world/map.h"
#include "world/robot.h"

namespace langrrt {

/// Physics and timing of one move. Documented here because the Python cross-check mirrors them.
struct PhysicsParams {
  double box2d_scale = 10.0;      ///< Box2D length units per metre: keeps 0.2 m objects in Box2D's sweet spot
  double move_duration = 0.25;    ///< simulated seconds per move
  int substeps = 8;               ///< Box2D steps per move, and collision checks along the motion
  double linear_damping = 8.0;    ///< 1/s; table friction, so pushed objects stop quickly
  double angular_damping = 8.0;   ///< 1/s
  double friction = 0.4;          ///< Coulomb friction between all bodies
  double density = 1.0;           ///< kg/m^2 (in Box2D units), the same for every object
  int velocity_iterations = 8;    ///< Box2D solver iterations
  int position_iterations = 3;    ///< Box2D solver iterations
  /// Depth (m) a pushed object may sink into static geometry before the push counts as driving
  /// it through a wall (the move is then invalid). Box2D's contact slop is ~1 mm at this scale.
  double penetration_tolerance = 0.005;
  /// Gap (m) between robot and button at which the button counts as pressed. A little more than
  /// contact, so that a move that ends against the button presses it.
  double button_press_distance = 0.03;
};

/// The physics every World reads: the defaults above, for the whole process. They change only
/// through setPhysicsParams, which exists so that the regression suite can show that a changed
/// world constant moves its goldens (never called while a plan runs; not thread-safe).
const PhysicsParams& physicsParams();
void setPhysicsParams(const PhysicsParams& p);

/// Why an extension produced nothing.
enum class Outcome { Ok, RobotBlocked, HeldBlocked, ObjectBlocked, OutOfBounds };

class World {
 public:
  /// Validates the map's geometry (objects inside bounds, clear of walls and of each other, the
  /// robot clear of static geometry); throws InputError naming the field.
  explicit World(Map map);
  /// Parses and validates a map JSON object.
  static World fromJson(const Json& j, const std::string& path = "map");

  const Map& map() const { return map_; }
  const StaticScene& scene() const { return scene_; }
  WorldState initialState() const { return langrrt::initialState(map_); }

  /// Parses a state against this map and checks its geometry like the map's.
  WorldState parseState(const Json& j, const std::string& path = "state") const;
  Json stateToJson(const WorldState& s) const { return langrrt::stateToJson(s, map_); }

  /// Applies `move` to `state`: the gripper command at the start pose, then the motion simulated
  /// over `substeps` steps. Returns nullopt if the move is invalid (the robot or what it holds
  /// would enter static geometry or leave the bounds, or a pushed object would be driven into
  /// static geometry); `why`, if given, receives the reason. Throws InputError for a move outside
  /// the step bounds or with non-finite numbers.
  std::optional<WorldState> extend(const WorldState& state, const Move& move,
                                   Outcome* why = nullptr) const;

  /// World-frame footprint of object `i` in `s` (the cup's lid instead when `lid`).
  Polygon footprint(const WorldState& s, int i, bool lid = false) const;
  /// Whether the robot at `pose`/`opening` overlaps static geometry (door per `door_open`).
  bool robotBlocked(const Pose2& pose, double opening, bool door_open) const;
  /// Whether the robot at `pose`, with the opening, held thing (kept in its grip) and door of `s`,
  /// would be blocked by static geometry or leave the bounds: the test each substep of a move passes.
  bool poseBlocked(const WorldState& s, const Pose2& pose, Outcome* why = nullptr) const;
  /// poseBlocked with the held thing's pose in the robot frame given (callers that test many
  /// poses of one state compute it once).
  bool blockedAt(const WorldState& s, const Pose2& pose, const Pose2& held_rel, Outcome* why = nullptr) const;
  /// Pose of what the robot holds (object or lid); only valid when holding.
  Pose2 heldPose(const WorldState& s) const;

 private:
  void validateGeometry(const WorldState& s, const std::string& objects_path, const std::string& robot_path,
                        double object_tolerance, double static_tolerance) const;
  bool openGripper(WorldState& s) const;
  bool closeGripper(WorldState& s) const;
  bool outOfBounds(const Polygon& p) const;
  const CollisionShape& heldShape(const WorldState& s, bool core) const;
  bool needsPhysics(const WorldState& s, const std::vector<Pose2>& path, const Pose2& held_rel) const;
  bool simulateContacts(WorldState& s, const std::vector<Pose2>& path, const Pose2& held_rel,
                        Outcome* why) const;

  Map map_;                                                   ///< the validated map
  StaticScene scene_;                                         ///< FCL static geometry
  std::shared_ptr<const CollisionShape> palm_, finger_;       ///< robot part shapes
  std::vector<std::shared_ptr<const CollisionShape>> shape_;  ///< per object, its footprint
  std::vector<std::shared_ptr<const CollisionShape>> core_;   ///< per object, shrunk by the tolerance
};

}  // namespace langrrt
