#include "navigation/navigate.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>

#include "planner/map_space.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace langrrt {

namespace {

constexpr double kCheckResolution = 0.01;  // metres (of SE(2) distance) between validity checks

// Uniform SE(2) samples from a generator of its own: OMPL's samplers draw their seeds from one
// process-wide generator, which would make a path depend on what was planned before it.
class SeededSE2Sampler : public ob::StateSampler {
 public:
  SeededSE2Sampler(const ob::StateSpace* space, std::uint64_t seed) : ob::StateSampler(space), gen_(seed) {}
  void sampleUniform(ob::State* state) override {
    const auto& b = space_->as<ob::SE2StateSpace>()->getBounds();
    auto* s = state->as<ob::SE2StateSpace::StateType>();
    s->setXY(uniform(b.low[0], b.high[0]), uniform(b.low[1], b.high[1]));
    s->setYaw(uniform(-kPi, kPi));
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    const auto* n = near->as<ob::SE2StateSpace::StateType>();
    auto* s = state->as<ob::SE2StateSpace::StateType>();
    s->setXY(n->getX() + uniform(-distance, distance), n->getY() + uniform(-distance, distance));
    s->setYaw(wrapAngle(n->getYaw() + uniform(-distance, distance)));
    space_->enforceBounds(state);
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stddev) override {
    std::normal_distribution<double> g(0.0, stddev);
    const auto* m = mean->as<ob::SE2StateSpace::StateType>();
    auto* s = state->as<ob::SE2StateSpace::StateType>();
    s->setXY(m->getX() + g(gen_), m->getY() + g(gen_));
    s->setYaw(wrapAngle(m->getYaw() + g(gen_)));
    space_->enforceBounds(state);
  }

 private:
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen_); }
  std::mt19937_64 gen_;  ///< this sampler's generator
};

Pose2 poseOf(const ob::State* st) {
  const auto* s = st->as<ob::SE2StateSpace::StateType>();
  return {s->getX(), s->getY(), s->getYaw()};
}

// The robot's hull (palm, fingers and the gap between them) at a pose.
Polygon robotHull(const Pose2& pose) {
  const double length = kPalmDepth + kFingerLength;
  return transformed(orientedBox({0.5 * (kFingerLength - kPalmDepth), 0.0}, length, kPalmWidth, 0.0), pose);
}

struct Body {
  int index;        // the object (or the cup whose lid this is)
  bool lid;         // the lid of cup `index`
  Polygon polygon;  // world-frame footprint in the state
  AABB box;
};

// The free movable bodies of `state` not in `ignore`: objects not inside a cup and not held, and
// lids lying off their cups. Fixed landmarks are static geometry already.
std::vector<Body> movableBodies(const World& world, const WorldState& s, const std::vector<int>& ignore,
                                const std::vector<int>& ignore_lids) {
  std::vector<Body> out;
  const Map& map = world.map();
  for (size_t i = 0; i < map.objects.size(); ++i) {
    const int idx = static_cast<int>(i);
    const bool ignored = std::find(ignore.begin(), ignore.end(), idx) != ignore.end();
    const ObjectState& o = s.objects[i];
    const bool held_obj = s.robot.holding == idx && !s.robot.holding_lid;
    const bool held_lid = s.robot.holding == idx && s.robot.holding_lid;
    if (!ignored && o.inside < 0 && !held_obj && !shapeInfo(map.objects[i].shape).fixed) {
      Polygon p = world.footprint(s, idx);
      out.push_back({idx, false, p, boundsOf(p)});
    }
    const bool lid_ignored = std::find(ignore_lids.begin(), ignore_lids.end(), idx) != ignore_lids.end();
    if (o.lid == Lid::Off && !held_lid && !lid_ignored) {
      Polygon p = world.footprint(s, idx, true);
      out.push_back({idx, true, p, boundsOf(p)});
    }
  }
  return out;
}

bool clearOf(const std::vector<Body>& bodies, const Polygon& p, double clearance) {
  const AABB box = boundsOf(p);
  for (const Body& b : bodies) {
    if (!box.overlaps(b.box, clearance)) continue;
    if (convexOverlap(p, b.polygon) || convexDistance(p, b.polygon) < clearance) return false;
  }
  return true;
}

// Validity of a pose against prepared bodies.
struct Checker {
  const World& world;
  const WorldState& state;
  std::vector<Body> bodies;
  double clearance;
  Pose2 held_rel;  // pose of the held thing in the robot's frame
  Polygon held_local;

  Checker(const World& w, const WorldState& s, const std::vector<int>& ignore, double c,
          const std::vector<int>& ignore_lids = {})
      : world(w), state(s), bodies(movableBodies(w, s, ignore, ignore_lids)), clearance(c) {
    if (s.robot.holding >= 0) {
      held_rel = s.robot.pose.inverse().compose(w.heldPose(s));
      const ObjectSpec& o = w.map().objects[s.robot.holding];
      held_local = localFootprint(o.shape, o.size);
    }
  }

  bool valid(const Pose2& pose) const {
    if (world.blockedAt(state, pose, held_rel)) return false;
    if (!clearOf(bodies, robotHull(pose), clearance)) return false;
    if (state.robot.holding >= 0 && !clearOf(bodies, transformed(held_local, pose.compose(held_rel)), clearance))
      return false;
    return true;
  }

  bool segment(const Pose2& a, const Pose2& b) const {
    const double turn = wrapAngle(b.theta - a.theta);
    const double len = std::hypot(b.x - a.x, b.y - a.y) + 0.25 * std::abs(turn);
    const int n = std::max(1, static_cast<int>(std::ceil(len / kCheckResolution)));
    for (int k = 1; k <= n; ++k) {
      const double t = static_cast<double>(k) / n;
      if (!valid({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), wrapAngle(a.theta + t * turn)})) return false;
    }
    return true;
  }
};

// The motion between two states as the world moves the robot: straight, turning uniformly.
class SegmentValidator : public ob::MotionValidator {
 public:
  SegmentValidator(const ob::SpaceInformationPtr& si, const Checker& c) : ob::MotionValidator(si), checker_(c) {}
  bool checkMotion(const ob::State* a, const ob::State* b) const override {
    return checker_.segment(poseOf(a), poseOf(b));
  }
  bool checkMotion(const ob::State* a, const ob::State* b, std::pair<ob::State*, double>& last) const override {
    // RRTConnect does not ask for the last valid state; report the start as the last valid one.
    if (checkMotion(a, b)) return true;
    si_->copyState(last.first, a);
    last.second = 0.0;
    return false;
  }

 private:
  const Checker& checker_;  ///< the pose test, not owned
};

}  // namespace

bool navigationValid(const World& world, const WorldState& state, const Pose2& pose, const std::vector<int>& ignore,
                     double clearance) {
  return Checker(world, state, ignore, clearance).valid(pose);
}

bool navigationSegmentValid(const World& world, const WorldState& state, const Pose2& a, const Pose2& b,
                            const std::vector<int>& ignore, double clearance) {
  const Checker c(world, state, ignore, clearance);
  return c.valid(a) && c.segment(a, b);
}

std::vector<Pose2> navigate(const World& world, const WorldState& state, const NavigationRequest& request) {
  std::vector<int> ignore = request.ignore, ignore_lids;
  {
    // What the robot is already against at the start may be touched: it could not leave otherwise.
    const Checker all(world, state, ignore, request.clearance);
    const Pose2& p = state.robot.pose;
    for (const Body& b : all.bodies) {
      const std::vector<Body> one{b};
      bool against = !clearOf(one, robotHull(p), request.clearance);
      if (state.robot.holding >= 0)
        against = against || !clearOf(one, transformed(all.held_local, p.compose(all.held_rel)), request.clearance);
      if (against) (b.lid ? ignore_lids : ignore).push_back(b.index);
    }
  }
  const Checker checker(world, state, ignore, request.clearance, ignore_lids);
  const Pose2 start = state.robot.pose;
  if (!checker.valid(start)) return {};
  std::vector<Pose2> goals;
  for (const Pose2& g : request.goals)
    if (checker.valid(g)) goals.push_back(g);
  if (goals.empty()) return {};
  for (const Pose2& g : goals)
    if (checker.segment(start, g)) return {start, g};

  auto space = mapSE2Space(world);
  const std::uint64_t seed = request.seed;
  space->setStateSamplerAllocator(
      [seed](const ob::StateSpace* s) { return std::make_shared<SeededSE2Sampler>(s, seed); });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker([&checker](const ob::State* s) { return checker.valid(poseOf(s)); });
  si->setMotionValidator(std::make_shared<SegmentValidator>(si, checker));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<ob::SE2StateSpace> s0(space);
  s0->setXY(start.x, start.y);
  s0->setYaw(start.theta);
  pdef->addStartState(s0);
  auto goal_states = std::make_shared<ob::GoalStates>(si);
  for (const Pose2& g : goals) {
    ob::ScopedState<ob::SE2StateSpace> sg(space);
    sg->setXY(g.x, g.y);
    sg->setYaw(g.theta);
    goal_states->addState(sg);
  }
  pdef->setGoal(goal_states);

  og::RRTConnect planner(si);
  planner.setProblemDefinition(pdef);
  planner.setup();
  long calls = 0;
  const long budget = request.max_iterations;
  const ob::PlannerTerminationCondition ptc([&calls, budget] { return ++calls > budget; });
  if (planner.solve(ptc) != ob::PlannerStatus::EXACT_SOLUTION) return {};
  auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
  std::vector<Pose2> raw;
  for (const ob::State* st : path->getStates()) raw.push_back(poseOf(st));
  // Greedy shortcut: from each kept pose, jump to the farthest one reachable in a straight motion.
  std::vector<Pose2> out{raw.front()};
  size_t i = 0;
  while (i + 1 < raw.size()) {
    size_t j = raw.size() - 1;
    while (j > i + 1 && !checker.segment(raw[i], raw[j])) --j;
    out.push_back(raw[j]);
    i = j;
  }
  return out;
}

}  // namespace langrrt
