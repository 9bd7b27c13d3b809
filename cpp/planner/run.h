// One plan from start to verdict, shared by the Python bindings and `langrrt-plan`: build the
// tree, return the path to the node most likely to complete the command, replay it through the
// world from the start, and judge it with the oracle (DESIGN §5, §7).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "language/oracle.h"
#include "planner/guide.h"
#include "planner/planner.h"
#include "world/world.h"

namespace langrrt {

struct PlanRequest {
  int nodes = kDefaultNodes;       ///< tree size to build
  std::uint64_t seed = 0;          ///< the planner's one seed
  std::optional<double> seconds;   ///< time budget in seconds (none: the node budget alone)
  std::vector<std::pair<std::string, std::string>> params;  ///< OMPL parameters of LangRRT, by name
  std::vector<int> budgets;        ///< node counts for `success_at`
  int selection_draws = 0;         ///< > 0: also report how often selection picks each node
  bool record_nodes = false;       ///< also report what the guide said of every node (parity tests)
};

/// What the guide said of one node.
struct NodeRecord {
  int clause = 0;
  double stop = 0, likelihood = 1, confidence = 0;
  MoveProposal proposal;
  int parent = -1;           ///< the parent node's index
  bool completes = false;    ///< the oracle: the path to this node completes the command (evaluation only)
};

struct PlanOutcome {
  int nodes = 0;                   ///< tree nodes built
  long iterations = 0;             ///< extensions attempted
  double seconds = 0.0;            ///< time in solve()
  std::string stopped_by;          ///< what ended the search: "nodes", "seconds", "solved" or "iterations"
  double stop_prob = 0.0;          ///< the returned node's stop probability
  int clause = 0;                  ///< the returned node's clause
  std::vector<WorldState> states;  ///< world states from the root to the returned node
  std::vector<Move> moves;         ///< the moves between them
  std::vector<std::array<double, 4>> tree;  ///< every edge (x0, y0, x1, y1)
  bool replay_identical = true;    ///< replaying the moves from the start gives the same states
  bool judged = false;             ///< an oracle judged the path (the episode has a command)
  bool success = false;            ///< its verdict on the replayed path
  std::string reason;              ///< why it is not satisfied
  std::optional<int> first_success_nodes;  ///< nodes built when the tree first held a completing node
  std::vector<bool> success_at;    ///< per budget: would the path returned from that many nodes succeed
  std::vector<Pose2> node_poses;   ///< with selection_draws: every node's pose
  std::vector<int> selection_counts;  ///< with selection_draws: how often selection picked each node
  std::vector<NodeRecord> node_records;  ///< with record_nodes: every node in the order built
};

/// Throws InputError unless `seconds` is a time budget: finite, above 0, at most kMostSeconds.
void checkSeconds(double seconds);

/// Plans from the world's initial state with `guide` (the oracle, if any, judges; `clauses` is
/// the command's clause count), until the node budget or the time budget, whichever comes first.
/// Throws InputError for a node or time budget out of range, an unknown parameter or a bad value,
/// and for `max_nodes` among the parameters (the budget is `nodes`).
PlanOutcome runPlanner(const World& world, Guide& guide, const Oracle* oracle, int clauses, const PlanRequest& request);

}  // namespace langrrt
