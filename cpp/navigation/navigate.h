// Collision-free robot paths for the expert (DESIGN §4): OMPL's RRTConnect over SE(2) from the
// robot's pose to any of a set of goal poses, keeping clear of static geometry (as a move is
// checked) and, by a clearance, of every movable object the caller has not allowed it to touch.
// The expert executes the path as moves through the physics; keeping away from objects is what
// lets a geometric path stand for a physical one (nothing is pushed on the way).
#pragma once

#include <cstdint>
#include <vector>

#include "world/world.h"

namespace langrrt {

/// What to plan: where to, what may be touched, and the budget.
struct NavigationRequest {
  std::vector<Pose2> goals;      ///< acceptable end poses (any one); invalid ones are dropped
  std::vector<int> ignore;       ///< object indices the robot and what it holds may come near (a cup's lid lying off is always avoided)
  double clearance = 0.03;       ///< gap (m) kept from movable objects not ignored
  int max_iterations = 5000;     ///< RRTConnect iterations before giving up
  std::uint64_t seed = 0;        ///< seed of the sampler: the same request gives the same path
};

/// Whether the robot at `pose`, with the opening and held thing of `state`, is clear of static
/// geometry and the bounds (as World::extend checks a move) and, by `clearance`, of the movable
/// objects of `state` not in `ignore`. Against objects the robot counts as its whole hull (palm,
/// fingers and the space between them), so nothing is scooped up between the fingers on the way.
bool navigationValid(const World& world, const WorldState& state, const Pose2& pose,
                     const std::vector<int>& ignore, double clearance);

/// Whether every pose on the straight motion a -> b (interpolated as a move is) is valid.
bool navigationSegmentValid(const World& world, const WorldState& state, const Pose2& a, const Pose2& b,
                            const std::vector<int>& ignore, double clearance);

/// Poses from the robot's pose in `state` to one of the goals, each straight segment between
/// consecutive poses valid, shortcut greedily; empty when no path was found within the budget.
/// Objects the robot already comes within the clearance of at the start are ignored (it could
/// not leave otherwise). Deterministic: the sampler has its own seeded generator, and the
/// budget counts iterations, not seconds.
std::vector<Pose2> navigate(const World& world, const WorldState& state, const NavigationRequest& request);

}  // namespace langrrt
