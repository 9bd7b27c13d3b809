// LangRRT: an RRT whose search a guide steers (Kuo, Katz, Barbu, "Deep compositional robotic
// planners that follow natural language commands", ICRA 2020; DESIGN §5).
//
// One iteration: draw K uniform configurations, find each one's nearest tree node, and pick one
// of the K with probability proportional to q(nearest)^tempering: the pick gives both the node to
// extend (chosen with probability ~ v(n) q(n), v(n) its Voronoi share, estimated by the K samples)
// and RRT's direction (the sample, which lies in that node's Voronoi cell). With q = 1 that is a
// single uniform sample extended from its nearest node: plain RRT, in distribution. Then, with
// the guide's confidence, the move is drawn from the guide's proposal instead; the move is
// extended through the world (an invalid move adds nothing), and the guide is evaluated at the
// new node. At the end the path to the node most likely to complete the command is returned.
// Cost per iteration: K nearest-neighbour queries; the estimate of v(n) is never stored, so it
// stays as cheap as RRT's own nearest-neighbour query as the tree grows.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include <ompl/base/Planner.h>
#include <ompl/datastructures/NearestNeighbors.h>

#include "planner/guide.h"
#include "world/render.h"
#include "world/world.h"

namespace langrrt {

/// The node budget: its one default (the bindings, langrrt-plan and Python read it) and its range,
/// checked once, by runPlanner.
constexpr int kDefaultNodes = 500;
constexpr int kMostNodes = 1000000;
/// The time budget's largest value in seconds (a day: no plan needs more, and a typo's 1e12 would
/// overflow OMPL's clock arithmetic). There is no default: without one the node budget alone binds.
constexpr double kMostSeconds = 86400.0;

/// A configuration: pose and finger opening.
struct Configuration {
  double x = 0, y = 0, theta = 0, opening = kMaxOpening;
};

class LangRRT : public ompl::base::Planner {
 public:
  /// A tree node: configuration, world state, guide state, and what the guide said of it.
  struct Node {
    ompl::base::State* state = nullptr;  ///< (x, y, theta, opening), for OMPL's planner data
    WorldState world;                    ///< the full world state
    int parent = -1;                     ///< index of the parent, -1 for the root
    Move move;                           ///< the move from the parent
    int clause = 0;                      ///< the clause this node works on
    GuideOutput guide;                   ///< the guide's evaluation of this node
    Configuration config;                ///< the robot's configuration, for nearest neighbours
  };

  /// `world` and `guide` are not owned and must outlive the planner.
  LangRRT(const World& world, Guide& guide, const WorldState& start, int clauses, std::uint64_t seed);
  ~LangRRT() override;

  ompl::base::PlannerStatus solve(const ompl::base::PlannerTerminationCondition& ptc) override;
  void setup() override;
  void clear() override;
  void getPlannerData(ompl::base::PlannerData& data) const override;

  /// Nodes in the order they were added (the root first).
  const std::vector<Node>& nodes() const { return nodes_; }
  /// Index of the node returned: the one most likely to complete the command (the start only if it does).
  int bestNode() const { return bestNodeWithin(static_cast<int>(nodes_.size())); }
  /// The node bestNode() would have returned had the tree stopped at its first `n` nodes.
  int bestNodeWithin(int n) const;
  /// Indices from the root to `node`.
  std::vector<int> pathTo(int node) const;

  // Tunables (declared as OMPL parameters too).
  void setStepSize(double s) { step_size_ = s; }
  double getStepSize() const { return step_size_; }
  void setVoronoiSamples(int k) { voronoi_samples_ = k; }
  int getVoronoiSamples() const { return voronoi_samples_; }
  void setGripperToggleProbability(double p) { gripper_toggle_ = p; }
  double getGripperToggleProbability() const { return gripper_toggle_; }
  void setStopThreshold(double t) { stop_threshold_ = t; }
  double getStopThreshold() const { return stop_threshold_; }
  void setTempering(double t) { tempering_ = t; }
  double getTempering() const { return tempering_; }
  void setMaxNodes(int n) { max_nodes_ = n; }
  int getMaxNodes() const { return max_nodes_; }
  /// Stop as soon as a node's stop probability passes the threshold at the last clause.
  void setStopEarly(bool b) { stop_early_ = b; }
  bool getStopEarly() const { return stop_early_; }
  /// How often each node would be selected in `draws` selections from the current tree (the
  /// selection step alone, no extension): for testing that selection follows v(n) q(n).
  std::vector<int> selectionCounts(int draws);
  /// Replaces the world's extension (for benchmarks: a geometric one without physics).
  using Extender = std::function<std::optional<WorldState>(const WorldState&, const Move&)>;
  void setExtender(Extender e) { extender_ = std::move(e); }
  /// Iterations of the last solve (attempted extensions, valid or not).
  long iterations() const { return iterations_; }
  /// What ended a solve: the node budget, the termination condition solve() was given (a time
  /// budget, say), the last clause completed (with stop_early), or the iteration cap.
  enum class Stop { Nodes, Condition, Solved, Iterations };
  /// What ended the last solve.
  Stop stoppedBy() const { return stopped_by_; }

 private:
  int addNode(Node node);
  void evaluate(Node& node, const Node* parent);
  /// Throws InputError naming the field when a guide's answer is out of range or not finite.
  static void checkAnswer(const GuideOutput& g);
  Move steer(const Node& from, double x, double y, double theta);
  /// One selection: the node to extend and the uniform sample (x, y, theta) that chose it.
  int select(double* x, double* y, double* theta);
  Move sampleProposal(const Node& from);
  double weight(const Node& n) const;
  static constexpr int kProbe = -1;  ///< the nearest-neighbour key of the sample being queried
  const Configuration& sampleOf(int i) const { return i == kProbe ? probe_ : nodes_[i].config; }

  const World& world_;                          ///< the world extended through (not owned)
  Guide& guide_;                                ///< the guide (not owned)
  WorldState start_;                            ///< the root's world state
  int clauses_;                                 ///< clauses of the command
  std::mt19937_64 rng_;                         ///< the one generator of this planner
  std::uint64_t seed_;                          ///< its seed, restored by clear()
  std::vector<Node> nodes_;                     ///< the tree
  std::unique_ptr<ompl::NearestNeighbors<int>> nn_;  ///< nearest node by SE(2) distance
  ObservationSpec obs_spec_;                    ///< observation size for guides that want images
  std::vector<uint8_t> obs_;                    ///< observation buffer
  Configuration probe_;                         ///< the sample being queried
  double step_size_ = 0.15;                     ///< longest translation of an RRT steer (m); calibrated, see docs/experiments.md
  int voronoi_samples_ = 8;                     ///< K: uniform samples per selection
  double gripper_toggle_ = 0.3;                 ///< chance an RRT move also toggles the gripper; calibrated, see docs/experiments.md
  double stop_threshold_ = 0.5;                 ///< stop probability that completes a clause
  double tempering_ = 1.0;                      ///< selection weight is q^tempering
  int max_nodes_ = kDefaultNodes;               ///< node budget
  bool stop_early_ = false;                     ///< finish when the last clause completes
  long iterations_ = 0;                         ///< attempted extensions of the last solve
  Stop stopped_by_ = Stop::Nodes;               ///< what ended the last solve
  Extender extender_;                           ///< how a move is extended (default: the world's)
  bool uniform_q_ = true;                       ///< every node so far has the root's q
  double first_q_ = 1.0;                        ///< the root's q
  std::vector<GuideQuery> queries_;             ///< reused batch buffers
  std::vector<GuideOutput> answers_;
};

/// Distance between configurations for nearest neighbours: metres, with 0.2 m per radian of
/// heading and 0.01 m per metre of opening.
double configurationDistance(const Configuration& a, const Configuration& b);

}  // namespace langrrt
