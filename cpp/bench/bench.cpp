#include "bench/bench.h"

#include <chrono>

#include <ompl/base/Goal.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/geometric/planners/rrt/RRT.h>

#include "planner/planner.h"

namespace langrrt {

namespace {

template <typename F>
double perSecond(F&& body, size_t batch, double min_seconds) {
  using clock = std::chrono::steady_clock;
  size_t done = 0;
  const auto t0 = clock::now();
  double elapsed = 0.0;
  do {
    for (size_t i = 0; i < batch; ++i) body(done + i);
    done += batch;
    elapsed = std::chrono::duration<double>(clock::now() - t0).count();
  } while (elapsed < min_seconds);
  return static_cast<double>(done) / elapsed;
}

volatile size_t g_sink = 0;  // keeps the optimiser from dropping the work

}  // namespace

double extensionsPerSecond(const World& world, const std::vector<BenchCase>& cases, double min_seconds) {
  return perSecond(
      [&](size_t i) {
        const BenchCase& c = cases[i % cases.size()];
        const auto next = world.extend(c.state, c.move);
        g_sink = g_sink + (next ? 1u : 0u);
      },
      cases.size(), min_seconds);
}

double nodePipelinePerSecond(const World& world, const std::vector<BenchCase>& cases,
                             const ObservationSpec& spec, double min_seconds) {
  std::vector<uint8_t> image(static_cast<size_t>(spec.size) * spec.size * 3);
  return perSecond(
      [&](size_t i) {
        const BenchCase& c = cases[i % cases.size()];
        const auto next = world.extend(c.state, c.move);
        renderObservation(world, next ? *next : c.state, spec, image.data());
        g_sink = g_sink + image[i % image.size()];
      },
      cases.size(), min_seconds);
}

double observationsPerSecond(const World& world, const std::vector<WorldState>& states,
                             const ObservationSpec& spec, double min_seconds) {
  std::vector<uint8_t> image(static_cast<size_t>(spec.size) * spec.size * 3);
  return perSecond(
      [&](size_t i) {
        renderObservation(world, states[i % states.size()], spec, image.data());
        g_sink = g_sink + image[i % image.size()];
      },
      states.size(), min_seconds);
}

double sceneViewsPerSecond(const World& world, const std::vector<WorldState>& states, const SceneSpec& spec,
                           double min_seconds) {
  std::vector<uint8_t> image(static_cast<size_t>(spec.size) * spec.size * 3);
  return perSecond(
      [&](size_t i) {
        renderScene(world, states[i % states.size()], spec, image.data());
        g_sink = g_sink + image[i % image.size()];
      },
      states.size(), min_seconds);
}

namespace {

namespace ob = ompl::base;

class NeverGoal : public ob::Goal {
 public:
  explicit NeverGoal(const ob::SpaceInformationPtr& si) : ob::Goal(si) {}
  bool isSatisfied(const ob::State*) const override { return false; }
};

// og::RRT with its tree size visible, so it can stop at a node count like LangRRT.
class CountingRRT : public ompl::geometric::RRT {
 public:
  using RRT::RRT;
  std::size_t size() const { return nn_ ? nn_->size() : 0; }
};

}  // namespace

PlannerOverhead plannerOverhead(int nodes, double side) {
  using clock = std::chrono::steady_clock;
  PlannerOverhead out;
  // OMPL's RRT on SE(2), range = the step size, an always-valid checker.
  {
    auto space = std::make_shared<ob::SE2StateSpace>();
    ob::RealVectorBounds b(2);
    b.setLow(0.0);
    b.setHigh(side);
    space->setBounds(b);
    auto si = std::make_shared<ob::SpaceInformation>(space);
    si->setStateValidityChecker([](const ob::State*) { return true; });
    si->setup();
    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    ob::ScopedState<ob::SE2StateSpace> start(space);
    start->setXY(side / 2, side / 2);
    start->setYaw(0.0);
    pdef->addStartState(start);
    pdef->setGoal(std::make_shared<NeverGoal>(si));
    CountingRRT rrt(si);
    rrt.setRange(kMaxStep);
    rrt.setProblemDefinition(pdef);
    rrt.setup();
    const auto t0 = clock::now();
    rrt.solve(ob::PlannerTerminationCondition([&] { return rrt.size() >= static_cast<std::size_t>(nodes); }));
    out.ompl_rrt_nodes_per_s = rrt.size() / std::chrono::duration<double>(clock::now() - t0).count();
  }
  // LangRRT with the null guide and a geometric extension (the robot moves, nothing else runs).
  {
    Map m;
    m.bounds = {0, 0, side, side};
    m.robot.pose = {side / 2, side / 2, 0.0};
    m.robot.opening = kMaxOpening;
    World world(m);
    NullGuide guide;
    LangRRT planner(world, guide, world.initialState(), 1, 1);
    planner.setMaxNodes(nodes);
    planner.setGripperToggleProbability(0.0);
    planner.setExtender([](const WorldState& s, const Move& mv) -> std::optional<WorldState> {
      WorldState next = s;
      const Pose2& p = s.robot.pose;
      const double c = std::cos(p.theta), sn = std::sin(p.theta);
      next.robot.pose = {p.x + c * mv.forward - sn * mv.lateral, p.y + sn * mv.forward + c * mv.lateral,
                         wrapAngle(p.theta + mv.turn)};
      return next;
    });
    planner.setup();
    const auto t0 = clock::now();
    planner.solve(ob::PlannerTerminationCondition([] { return false; }));
    out.langrrt_nodes_per_s = planner.nodes().size() / std::chrono::duration<double>(clock::now() - t0).count();
  }
  return out;
}

}  // namespace langrrt
