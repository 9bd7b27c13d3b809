#include <gtest/gtest.h>

#include "world/errors.h"
#include "language/oracle.h"
#include "scenes.h"

using namespace langrrt;
using namespace langrrt::test;

TEST(Command, TreesAreCheckedAgainstTheGrammar) {
  EXPECT_EQ(toSexpr(parseCommandTree("( push (red  block) (towards house) )")), "(push (red block) (towards house))");
  EXPECT_THROW(parseCommandTree("(approach (towards ball))"), InputError);
  EXPECT_THROW(parseCommandTree("(grab ball (towards cup))"), InputError);  // grab takes no destination
  EXPECT_THROW(parseCommandTree("(seq (approach ball) (seq (touch cup)))"), InputError);
  EXPECT_EQ(describe(parseCommandTree("(approach (below (orange ball) (black triangle)))").children[0]),
            "the orange ball below the black triangle");
}

TEST(Oracle, PushIsJudgedOnThePhysicsAndExplained) {
  // Drive into a block: the push counts once it has moved 0.3 m, and the failure says how far.
  const World w = World::fromJson(roomJson("[" + object(0, "block", 1.6, 2.0) + "]"));
  const Oracle oracle(w, "(push block)", w.initialState());
  std::vector<WorldState> states{w.initialState()};
  WorldState s = w.initialState();
  for (int i = 0; i < 7; ++i) {
    s = *w.extend(s, Move{0.1, 0.0, 0.0, Gripper::Keep});
    states.push_back(s);
  }
  const Verdict early = oracle.judge(states);
  EXPECT_FALSE(early.satisfied);
  EXPECT_NE(early.reason.find("the block moved 0.19 m, needs 0.30 m"), std::string::npos) << early.reason;
  for (int i = 0; i < 2; ++i) {
    s = *w.extend(s, Move{0.1, 0.0, 0.0, Gripper::Keep});
    states.push_back(s);
  }
  EXPECT_TRUE(oracle.judge(states).satisfied);
  // Incremental: the same answer node by node.
  OracleProgress p = oracle.start(states.front());
  for (size_t i = 1; i < states.size(); ++i) p = oracle.advance(p, states[i]);
  EXPECT_TRUE(p.satisfied);
}
