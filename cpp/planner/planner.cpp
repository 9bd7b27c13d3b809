#include "planner/planner.h"

#include <sstream>

#include <cmath>
#include <sstream>

#include <ompl/base/Goal.h>
#include <ompl/base/PlannerData.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/datastructures/NearestNeighborsGNATNoThreadSafety.h>

#include "world/errors.h"
#include "planner/map_space.h"

namespace ob = ompl::base;

namespace langrrt {

namespace {

constexpr double kRadianWeight = 0.2;    // metres a radian of heading counts for in nearest-neighbour distance
constexpr double kOpeningWeight = 0.01;  // and a metre of finger opening (only to tell nodes apart)

ob::SpaceInformationPtr makeSpace(const World& world) {
  auto se2 = mapSE2Space(world);
  auto opening = std::make_shared<ob::RealVectorStateSpace>(1);
  opening->setBounds(kMinOpening, kMaxOpening);
  auto space = std::make_shared<ob::CompoundStateSpace>();
  space->addSubspace(se2, 1.0);
  space->addSubspace(opening, 0.1);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  // Validity is the world's: a move that cannot be made is never added.
  si->setStateValidityChecker([](const ob::State*) { return true; });
  si->setup();
  return si;
}

// The goal of a language plan is the command, judged by the guide: no configuration is a goal.
class CommandGoal : public ob::Goal {
 public:
  explicit CommandGoal(const ob::SpaceInformationPtr& si) : ob::Goal(si) {}
  bool isSatisfied(const ob::State*) const override { return false; }
};

}  // namespace

double configurationDistance(const Configuration& a, const Configuration& b) {
  // Called thousands of times per query: sqrt rather than hypot, and the heading difference of
  // two angles in (-pi, pi] folded without fmod.
  const double dx = a.x - b.x, dy = a.y - b.y;
  double dt = std::abs(a.theta - b.theta);
  if (dt > kPi) dt = 2.0 * kPi - dt;
  return std::sqrt(dx * dx + dy * dy) + kRadianWeight * dt + kOpeningWeight * std::abs(a.opening - b.opening);
}

void NullGuide::evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) {
  out.assign(batch.size(), GuideOutput{});
}

void OracleGuide::evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) {
  out.resize(batch.size());
  for (size_t i = 0; i < batch.size(); ++i) {
    const GuideQuery& q = batch[i];
    auto progress = std::make_shared<OracleProgress>(
        q.parent && *q.parent ? oracle_.advance(*static_cast<const OracleProgress*>(q.parent->get()), *q.state)
                              : oracle_.start(*q.state));
    GuideOutput& o = out[i];
    o = GuideOutput{};
    o.stop = progress->satisfied || progress->clause > q.clause ? 1.0 : 0.0;
    o.state = std::move(progress);
  }
}

LangRRT::LangRRT(const World& world, Guide& guide, const WorldState& start, int clauses, std::uint64_t seed)
    : ob::Planner(makeSpace(world), "LangRRT"),
      world_(world),
      guide_(guide),
      start_(start),
      clauses_(std::max(1, clauses)),
      rng_(seed),
      seed_(seed) {
  specs_.approximateSolutions = true;
  declareParam<double>("step_size", this, &LangRRT::setStepSize, &LangRRT::getStepSize, "0.01:0.01:0.15");
  declareParam<int>("voronoi_samples", this, &LangRRT::setVoronoiSamples, &LangRRT::getVoronoiSamples, "1:1:64");
  declareParam<double>("gripper_toggle_probability", this, &LangRRT::setGripperToggleProbability,
                       &LangRRT::getGripperToggleProbability, "0.:0.01:1.");
  declareParam<double>("stop_threshold", this, &LangRRT::setStopThreshold, &LangRRT::getStopThreshold, "0.:0.01:1.");
  declareParam<double>("tempering", this, &LangRRT::setTempering, &LangRRT::getTempering, "0.:0.1:4.");
  declareParam<int>("max_nodes", this, &LangRRT::setMaxNodes, &LangRRT::getMaxNodes,
                    "1:1:" + std::to_string(kMostNodes));
  declareParam<bool>("stop_early", this, &LangRRT::setStopEarly, &LangRRT::getStopEarly, "0,1");
  obs_.resize(static_cast<size_t>(obs_spec_.size) * obs_spec_.size * 3);
  auto pdef = std::make_shared<ob::ProblemDefinition>(si_);
  ob::ScopedState<> s(si_);
  s[0] = start.robot.pose.x;
  s[1] = start.robot.pose.y;
  s[2] = start.robot.pose.theta;
  s[3] = start.robot.opening;
  pdef->addStartState(s);
  pdef->setGoal(std::make_shared<CommandGoal>(si_));
  setProblemDefinition(pdef);
}

LangRRT::~LangRRT() { clear(); }

void LangRRT::setup() {
  ob::Planner::setup();
  if (!nn_) {
    // GNAT: exact nearest neighbours in about logarithmic time, which keeps the K queries of the
    // Voronoi estimate cheap as the tree grows. Its pivots come from OMPL's process-wide generator,
    // but an exact search returns the same node whatever the pivots, barring exact ties; the
    // metric includes the opening and no node repeats its parent's state, so ties do not occur.
    nn_ = std::make_unique<ompl::NearestNeighborsGNATNoThreadSafety<int>>();
    nn_->setDistanceFunction([this](const int& a, const int& b) { return configurationDistance(sampleOf(a), sampleOf(b)); });
  }
}

void LangRRT::clear() {
  ob::Planner::clear();
  for (Node& n : nodes_)
    if (n.state) si_->freeState(n.state);
  nodes_.clear();
  uniform_q_ = true;
  if (nn_) nn_->clear();
  rng_.seed(seed_);
  iterations_ = 0;
}

double LangRRT::weight(const Node& n) const {
  return tempering_ == 1.0 ? n.guide.likelihood : std::pow(std::max(0.0, n.guide.likelihood), tempering_);
}

void LangRRT::evaluate(Node& node, const Node* parent) {
  GuideQuery q;
  q.parent = parent ? &parent->guide.state : nullptr;
  q.state = &node.world;
  q.move = node.move;
  q.clause = node.clause;
  if (guide_.needsObservation()) {
    renderObservation(world_, node.world, obs_spec_, obs_.data());
    q.observation = obs_.data();
  }
  queries_.assign(1, q);
  guide_.evaluate(queries_, answers_);
  if (answers_.size() != 1)
    throw InputError("guide: evaluate returned " + std::to_string(answers_.size()) + " results for 1 query");
  node.guide = std::move(answers_[0]);
  checkAnswer(node.guide);
}

void LangRRT::checkAnswer(const GuideOutput& g) {
  // A bad answer is an error naming the field, never a number taken as it comes: NaN would
  // poison selection and sampling silently, a stop or confidence outside [0, 1] means the guide
  // has a bug, not a preference.
  auto bad = [](const std::string& field, const std::string& rule, double v) {
    std::ostringstream os;
    os << "guide: " << field << " must be " << rule << ", got " << v;
    return InputError(os.str());
  };
  if (!std::isfinite(g.likelihood) || g.likelihood < 0) throw bad("likelihood", "a finite number >= 0", g.likelihood);
  if (!(g.stop >= 0.0 && g.stop <= 1.0)) throw bad("stop", "a probability in [0, 1]", g.stop);
  if (!(g.confidence >= 0.0 && g.confidence <= 1.0)) throw bad("confidence", "a probability in [0, 1]", g.confidence);
  static const char* axis[] = {"forward", "lateral", "turn"};
  static const char* grip[] = {"keep", "open", "close"};
  double total = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(g.proposal.mean[k]))
      throw bad(std::string("proposal mean[") + axis[k] + "]", "finite", g.proposal.mean[k]);
    if (!std::isfinite(g.proposal.stddev[k]) || g.proposal.stddev[k] < 0)
      throw bad(std::string("proposal stddev[") + axis[k] + "]", "a finite number >= 0", g.proposal.stddev[k]);
    if (!std::isfinite(g.proposal.gripper[k]) || g.proposal.gripper[k] < 0)
      throw bad(std::string("proposal gripper[") + grip[k] + "]", "a finite chance >= 0", g.proposal.gripper[k]);
    total += g.proposal.gripper[k];
  }
  if (!(total > 0)) throw bad("proposal gripper", "chances with a positive sum", total);
}

int LangRRT::addNode(Node node) {
  node.state = si_->allocState();
  auto* cs = node.state->as<ob::CompoundState>();
  auto* se2 = cs->as<ob::SE2StateSpace::StateType>(0);
  se2->setXY(node.world.robot.pose.x, node.world.robot.pose.y);
  se2->setYaw(node.world.robot.pose.theta);
  cs->as<ob::RealVectorStateSpace::StateType>(1)->values[0] = node.world.robot.opening;
  const RobotState& r = node.world.robot;
  node.config = {r.pose.x, r.pose.y, r.pose.theta, r.opening};
  if (nodes_.empty()) first_q_ = node.guide.likelihood;
  uniform_q_ = uniform_q_ && node.guide.likelihood == first_q_;
  nodes_.push_back(std::move(node));
  const int idx = static_cast<int>(nodes_.size()) - 1;
  nn_->add(idx);
  return idx;
}

Move LangRRT::steer(const Node& from, double x, double y, double theta) {
  const Pose2& p = from.world.robot.pose;
  const Vec2 local = p.inverseApply({x, y});
  double len = norm(local);
  Move m;
  const double scale = len > step_size_ ? step_size_ / len : 1.0;
  m.forward = local.x * scale;
  m.lateral = local.y * scale;
  m.turn = std::clamp(wrapAngle(theta - p.theta), -kMaxTurn, kMaxTurn);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (u(rng_) < gripper_toggle_) m.gripper = from.world.robot.opening < kMaxOpening ? Gripper::Open : Gripper::Close;
  return m;
}

Move LangRRT::sampleProposal(const Node& from) {
  const MoveProposal& p = from.guide.proposal;
  std::normal_distribution<double> n(0.0, 1.0);
  Move m;
  m.forward = p.mean[0] + p.stddev[0] * n(rng_);
  m.lateral = p.mean[1] + p.stddev[1] * n(rng_);
  m.turn = std::clamp(p.mean[2] + p.stddev[2] * n(rng_), -kMaxTurn, kMaxTurn);
  const double len = std::hypot(m.forward, m.lateral);
  if (len > kMaxStep) m.forward *= kMaxStep / len, m.lateral *= kMaxStep / len;
  std::discrete_distribution<int> g({std::max(0.0, p.gripper[0]), std::max(0.0, p.gripper[1]), std::max(0.0, p.gripper[2])});
  m.gripper = static_cast<Gripper>(g(rng_));
  return m;
}

ob::PlannerStatus LangRRT::solve(const ob::PlannerTerminationCondition& ptc) {
  checkValidity();
  if (nodes_.empty()) {
    Node root;
    root.world = start_;
    evaluate(root, nullptr);
    addNode(std::move(root));
  }
  // Iterations are capped too, so that a world where nearly every move is invalid still ends.
  const long max_iterations = 50L * max_nodes_ + 1000;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (true) {
    // The node budget is asked before the condition: a tree that reaches its budget is the tree
    // grown without the condition (a time budget that has not run out draws nothing from rng_),
    // and says so, even where the clock runs out at the same node.
    if (static_cast<int>(nodes_.size()) >= max_nodes_) {
      stopped_by_ = Stop::Nodes;
      break;
    }
    if (iterations_ >= max_iterations) {
      stopped_by_ = Stop::Iterations;
      break;
    }
    if (ptc) {
      stopped_by_ = Stop::Condition;
      break;
    }
    ++iterations_;
    double tx, ty, tt;
    const int from = select(&tx, &ty, &tt);
    const Node& parent = nodes_[from];
    const Move move = u(rng_) < parent.guide.confidence ? sampleProposal(parent) : steer(parent, tx, ty, tt);
    auto next = extender_ ? extender_(parent.world, move) : world_.extend(parent.world, move);
    if (!next || *next == parent.world) continue;  // invalid, or a move that changed nothing
    Node child;
    child.world = std::move(*next);
    child.parent = from;
    child.move = move;
    child.clause = parent.clause + (parent.guide.stop >= stop_threshold_ && parent.clause + 1 < clauses_ ? 1 : 0);
    evaluate(child, &nodes_[from]);
    const bool done = child.clause == clauses_ - 1 && child.guide.stop >= stop_threshold_;
    addNode(std::move(child));
    if (done && stop_early_) {
      stopped_by_ = Stop::Solved;
      break;
    }
  }
  const int best = bestNode();
  const Node& n = nodes_[best];
  const bool exact = n.clause == clauses_ - 1 && n.guide.stop >= stop_threshold_;
  return {exact ? ob::PlannerStatus::EXACT_SOLUTION : ob::PlannerStatus::APPROXIMATE_SOLUTION};
}

int LangRRT::select(double* x, double* y, double* theta) {
  // K uniform samples, importance-resampled by the q of their nearest nodes.
  const AABB& b = world_.map().bounds;
  std::uniform_real_distribution<double> ux(b.xmin, b.xmax), uy(b.ymin, b.ymax), ut(-kPi, kPi), u(0.0, 1.0);
  // While every node has the same q, resampling is uniform over the K samples: one sample has
  // the same distribution and saves K - 1 nearest-neighbour queries (plain RRT, RRT+Oracle).
  const int k = uniform_q_ ? 1 : std::clamp(voronoi_samples_, 1, 64);
  Configuration samples[64];
  int near[64];
  double w[64];
  double total = 0.0;
  for (int i = 0; i < k; ++i) {
    samples[i] = {ux(rng_), uy(rng_), ut(rng_), kMaxOpening};
    probe_ = samples[i];
    near[i] = nn_->nearest(kProbe);
    w[i] = weight(nodes_[near[i]]);
    total += w[i];
  }
  int pick = 0;
  if (k > 1) {
    if (total > 0) {
      double r = u(rng_) * total;
      for (pick = 0; pick < k - 1 && r >= w[pick]; ++pick) r -= w[pick];
    } else {
      pick = std::uniform_int_distribution<int>(0, k - 1)(rng_);
    }
  }
  *x = samples[pick].x, *y = samples[pick].y, *theta = samples[pick].theta;
  return near[pick];
}

std::vector<int> LangRRT::selectionCounts(int draws) {
  std::vector<int> counts(nodes_.size(), 0);
  double x, y, t;
  for (int i = 0; i < draws && !nodes_.empty(); ++i) ++counts[select(&x, &y, &t)];
  return counts;
}

int LangRRT::bestNodeWithin(int n) const {
  // The deepest clause first, then the highest stop probability, then the earliest node. The
  // start is the answer only when it completes the command: an empty path is never a guess (a
  // learned guide may rate the start highest when it rates everything low).
  const size_t count = std::min(nodes_.size(), static_cast<size_t>(std::max(n, 1)));
  const Node& root = nodes_[0];
  if (count == 1 || (root.clause == clauses_ - 1 && root.guide.stop >= stop_threshold_)) return 0;
  int best = 1;
  double best_score = -1.0;
  for (size_t i = 1; i < count; ++i) {
    const double score = nodes_[i].clause + std::clamp(nodes_[i].guide.stop, 0.0, 1.0);
    if (score > best_score) best_score = score, best = static_cast<int>(i);
  }
  return best;
}

std::vector<int> LangRRT::pathTo(int node) const {
  std::vector<int> path;
  for (int i = node; i >= 0; i = nodes_[i].parent) path.push_back(i);
  std::reverse(path.begin(), path.end());
  return path;
}

void LangRRT::getPlannerData(ob::PlannerData& data) const {
  ob::Planner::getPlannerData(data);
  for (size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].parent < 0)
      data.addStartVertex(ob::PlannerDataVertex(nodes_[i].state, static_cast<int>(i)));
    else
      data.addEdge(ob::PlannerDataVertex(nodes_[nodes_[i].parent].state, nodes_[i].parent),
                   ob::PlannerDataVertex(nodes_[i].state, static_cast<int>(i)));
  }
  const int best = bestNode();
  data.addGoalVertex(ob::PlannerDataVertex(nodes_[best].state, best));
}

}  // namespace langrrt
