#include <gtest/gtest.h>

#include <ompl/base/PlannerData.h>

#include <cmath>

#include "planner/planner.h"
#include "planner/run.h"
#include "world/errors.h"
#include "scenes.h"

using namespace langrrt;
using namespace langrrt::test;

namespace {
ompl::base::PlannerTerminationCondition never() {
  return ompl::base::PlannerTerminationCondition([] { return false; });
}
}  // namespace

TEST(LangRRT, BuildsTheBudgetDeterministicallyAndExportsTheTree) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 2.5, 2.0) + "]"));
  NullGuide guide;
  LangRRT a(w, guide, w.initialState(), 1, 7), b(w, guide, w.initialState(), 1, 7);
  for (LangRRT* p : {&a, &b}) {
    p->setMaxNodes(200);
    p->setup();
    p->solve(never());
  }
  ASSERT_EQ(a.nodes().size(), 200u);
  for (size_t i = 0; i < a.nodes().size(); ++i) {
    EXPECT_EQ(a.nodes()[i].world, b.nodes()[i].world);
    EXPECT_EQ(a.nodes()[i].parent, b.nodes()[i].parent);
  }
  ompl::base::PlannerData data(a.getSpaceInformation());
  a.getPlannerData(data);
  EXPECT_EQ(data.numVertices(), 200u);
  EXPECT_EQ(data.numEdges(), 199u);
  // clear() restarts from the same seed: the same tree again.
  a.clear();
  a.solve(never());
  EXPECT_EQ(a.nodes().back().world, b.nodes().back().world);
}

TEST(LangRRT, OracleGuideFindsAnEasyCommand) {
  const World w = World::fromJson(roomJson("[" + object(0, "ball", 1.8, 2.4, "small", "red") + "]"));
  const Oracle oracle(w, "(touch (red ball))", w.initialState());
  OracleGuide guide(oracle);
  LangRRT p(w, guide, w.initialState(), 1, 0);
  p.setMaxNodes(3000);
  p.setStopEarly(true);
  p.setup();
  const auto status = p.solve(never());
  EXPECT_EQ(status, ompl::base::PlannerStatus::EXACT_SOLUTION);
  std::vector<WorldState> states;
  for (int i : p.pathTo(p.bestNode())) states.push_back(p.nodes()[i].world);
  EXPECT_TRUE(oracle.judge(states).satisfied);
}

TEST(LangRRT, ATimeBudgetEndsTheSearchAndSaysSo) {
  // 1e6 nodes would take minutes; 0.05 s ends it long before (counted, not timed: a loaded
  // machine only grows fewer nodes).
  const World w = World::fromJson(roomJson("[" + object(0, "block", 2.5, 2.0) + "]"));
  NullGuide guide;
  PlanRequest req;
  req.nodes = kMostNodes;
  req.seconds = 0.05;
  const PlanOutcome o = runPlanner(w, guide, nullptr, 1, req);
  EXPECT_EQ(o.stopped_by, "seconds");
  EXPECT_GE(o.nodes, 1);
  EXPECT_LT(o.nodes, kMostNodes);
}

TEST(LangRRT, ANodeBudgetReachedFirstGivesTheTreeGrownWithoutAClock) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 2.5, 2.0) + "]"));
  NullGuide guide;
  PlanRequest plain;
  plain.nodes = 150;
  plain.seed = 3;
  PlanRequest timed = plain;
  timed.seconds = 600.0;
  const PlanOutcome a = runPlanner(w, guide, nullptr, 1, plain), b = runPlanner(w, guide, nullptr, 1, timed);
  EXPECT_EQ(a.stopped_by, "nodes");
  EXPECT_EQ(b.stopped_by, "nodes");
  EXPECT_EQ(b.nodes, 150);
  EXPECT_EQ(a.tree, b.tree);
  EXPECT_EQ(a.states, b.states);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(LangRRT, ABadTimeBudgetIsAnInputErrorNamingIt) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 2.5, 2.0) + "]"));
  NullGuide guide;
  for (double bad : {0.0, -1.0, std::nan(""), HUGE_VAL, kMostSeconds * 2}) {
    PlanRequest req;
    req.seconds = bad;
    try {
      runPlanner(w, guide, nullptr, 1, req);
      ADD_FAILURE() << "accepted seconds = " << bad;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("seconds: expected a time budget above 0", 0), 0u) << e.what();
    }
  }
}
