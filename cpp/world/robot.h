// The robot: a palm with two sliding L-shaped fingers on a free-flying base.
// Robot frame: +x forward (the way the fingers point), +y to the robot's left; the pose is the
// point midway between the finger roots. Dimensions in metres.
#pragma once

#include <array>

#include "world/geometry.h"

namespace langrrt {

constexpr double kPalmDepth = 0.08;        ///< palm extent behind the finger roots
constexpr double kPalmWidth = 0.40;        ///< palm width: the robot's footprint across
constexpr double kFingerLength = 0.22;     ///< how far each finger reaches forward
constexpr double kFingerThickness = 0.03;  ///< finger thickness
constexpr double kMaxOpening = kPalmWidth - 2 * kFingerThickness;  ///< inner gap, fully open
constexpr double kMinOpening = 0.02;       ///< inner gap, closed on nothing
constexpr double kGraspClearance = 0.004;  ///< gap left on each side when closed on an object
constexpr double kMaxStep = 0.15;          ///< longest translation of one move (m)
constexpr double kMaxTurn = 0.6;           ///< largest rotation of one move (rad)

/// Gripper command of a move.
enum class Gripper { Keep = 0, Open = 1, Close = 2 };

/// A motion primitive: translation (forward, lateral) and turn in the robot's frame at the start
/// of the move, then the gripper command is applied before moving.
struct Move {
  double forward = 0.0;   ///< metres along the robot's +x
  double lateral = 0.0;   ///< metres along the robot's +y (left)
  double turn = 0.0;      ///< radians, counter-clockwise
  Gripper gripper = Gripper::Keep;
};

/// The three rigid parts of the robot (palm, left finger, right finger) in the world frame,
/// each an oriented rectangle.
std::array<Polygon, 3> robotParts(const Pose2& pose, double opening);

/// The region between the fingers, in the world frame: what a closing grasp can hold.
Polygon graspRegion(const Pose2& pose, double opening);

/// Length, width and centre (robot frame) of each part, for building physics and collision
/// shapes: index 0 palm, 1 left finger, 2 right finger.
struct PartBox {
  Vec2 centre;
  double length;
  double width;
};
std::array<PartBox, 3> robotPartBoxes(double opening);

}  // namespace langrrt
