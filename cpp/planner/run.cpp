#include "planner/run.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>

#include "planner/planner.h"
#include "world/errors.h"

namespace langrrt {

void checkSeconds(double seconds) {
  if (std::isfinite(seconds) && seconds > 0 && seconds <= kMostSeconds) return;
  std::ostringstream os;
  os << "seconds: expected a time budget above 0 and at most " << kMostSeconds << " s, got " << seconds;
  throw InputError(os.str());
}

PlanOutcome runPlanner(const World& world, Guide& guide, const Oracle* oracle, int clauses, const PlanRequest& request) {
  if (request.nodes < 1 || request.nodes > kMostNodes)
    throw InputError("nodes: expected 1 to " + std::to_string(kMostNodes));
  if (request.seconds) checkSeconds(*request.seconds);
  const WorldState start = world.initialState();
  LangRRT planner(world, guide, start, clauses, request.seed);
  planner.setMaxNodes(request.nodes);
  for (const auto& [key, value] : request.params) {
    // One budget: a second one among the parameters would silently replace `nodes`.
    if (key == "max_nodes") throw InputError("planner: max_nodes: the node budget is nodes (give nodes, not max_nodes)");
    if (!planner.params().hasParam(key)) throw InputError("planner: unknown parameter '" + key + "'");
    if (!planner.params().setParam(key, value)) throw InputError("planner: bad value for '" + key + "'");
  }
  planner.setup();
  const auto t0 = std::chrono::steady_clock::now();
  // The time budget is OMPL's own timed condition; the node budget is the planner's max_nodes,
  // which solve() asks first, so that where the nodes bind the tree is the one grown without a
  // clock: whichever comes first ends the search.
  const auto ptc = request.seconds ? ompl::base::timedPlannerTerminationCondition(*request.seconds)
                                   : ompl::base::PlannerTerminationCondition([] { return false; });
  planner.solve(ptc);
  PlanOutcome r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  switch (planner.stoppedBy()) {
    case LangRRT::Stop::Nodes: r.stopped_by = "nodes"; break;
    case LangRRT::Stop::Condition: r.stopped_by = "seconds"; break;  // the only condition given is the clock
    case LangRRT::Stop::Solved: r.stopped_by = "solved"; break;
    case LangRRT::Stop::Iterations: r.stopped_by = "iterations"; break;
  }
  const auto& ns = planner.nodes();
  const int best = planner.bestNode();
  r.nodes = static_cast<int>(ns.size());
  r.iterations = planner.iterations();
  r.stop_prob = ns[best].guide.stop;
  r.clause = ns[best].clause;
  std::vector<WorldState> replayed{start};
  for (int k : planner.pathTo(best)) {
    const auto& n = ns[k];
    r.states.push_back(n.world);
    if (n.parent < 0) continue;
    r.moves.push_back(n.move);
    auto next = world.extend(replayed.back(), n.move);  // replay from the start: the same world
    if (!next || !(*next == n.world)) r.replay_identical = false;
    replayed.push_back(next ? *next : replayed.back());
  }
  for (size_t i = 1; i < ns.size(); ++i) {
    const Pose2& a = ns[ns[i].parent].world.robot.pose;
    const Pose2& b = ns[i].world.robot.pose;
    r.tree.push_back({a.x, a.y, b.x, b.y});
  }
  if (request.selection_draws > 0) {
    for (const auto& n : ns) r.node_poses.push_back(n.world.robot.pose);
    r.selection_counts = planner.selectionCounts(request.selection_draws);
  }
  if (request.record_nodes)
    for (const auto& n : ns)
      r.node_records.push_back({n.clause, n.guide.stop, n.guide.likelihood, n.guide.confidence, n.guide.proposal, n.parent});
  if (oracle) {
    r.judged = true;
    const Verdict v = oracle->judge(replayed);
    r.success = v.satisfied && r.replay_identical;
    r.reason = v.reason;
    // Search against stopping: the first node (in the order built) whose path from the root
    // completes the command, the oracle carried down the tree (one step per node).
    std::vector<OracleProgress> progress;
    progress.reserve(ns.size());
    for (size_t i = 0; i < ns.size(); ++i) {
      progress.push_back(i == 0 ? oracle->start(ns[0].world) : oracle->advance(progress[ns[i].parent], ns[i].world));
      if (progress.back().satisfied && !r.first_success_nodes) r.first_success_nodes = static_cast<int>(i) + 1;
      if (request.record_nodes) r.node_records[i].completes = progress.back().satisfied;
    }
    // Success had the budget been smaller: the node the planner would have returned from its
    // first b nodes (the tree grows the same way up to there), judged as above.
    for (int b : request.budgets) r.success_at.push_back(progress[planner.bestNodeWithin(b)].satisfied && r.replay_identical);
  }
  return r;
}

}  // namespace langrrt
