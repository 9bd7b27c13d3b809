#include <gtest/gtest.h>

#include <ompl/base/PlannerData.h>

#include "planner/planner.h"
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
