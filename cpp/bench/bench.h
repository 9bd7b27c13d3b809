// Timing loops for `langrrt bench`, in C++ so the figures are the core's, not the bindings'.
#pragma once

#include <vector>

#include "world/render.h"
#include "world/world.h"

namespace langrrt {

struct BenchCase {
  WorldState state;  ///< the state to restore
  Move move;         ///< the move to simulate from it
};

/// Extensions per second over `cases`, cycled for at least `min_seconds`.
double extensionsPerSecond(const World& world, const std::vector<BenchCase>& cases, double min_seconds);
/// Extension plus the observation at the new state, per second.
double nodePipelinePerSecond(const World& world, const std::vector<BenchCase>& cases,
                             const ObservationSpec& spec, double min_seconds);
/// Observations per second of the given states.
/// Scene views rendered per second (the whole map, no robot).
double sceneViewsPerSecond(const World& world, const std::vector<WorldState>& states, const SceneSpec& spec,
                           double min_seconds);
double observationsPerSecond(const World& world, const std::vector<WorldState>& states,
                             const ObservationSpec& spec, double min_seconds);

/// Planner overhead: nodes per second of LangRRT (null guide, geometric extension, no physics)
/// and of OMPL's stock ompl::geometric::RRT on the same SE(2) space with an always-valid checker,
/// both building `nodes` nodes from the centre of an empty `side` x `side` m world.
struct PlannerOverhead {
  double langrrt_nodes_per_s = 0;
  double ompl_rrt_nodes_per_s = 0;
};
PlannerOverhead plannerOverhead(int nodes, double side = 10.0);

}  // namespace langrrt
