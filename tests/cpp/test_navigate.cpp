#include <gtest/gtest.h>

#include "navigation/navigate.h"
#include "scenes.h"

using namespace langrrt;
using namespace langrrt::test;

TEST(Navigate, FindsTheSameValidPathEveryTimeAndKeepsClearOfObjects) {
  // A ball between the robot (at 1, 2 facing +x) and the goal beyond it.
  const World w = World::fromJson(roomJson("[" + object(0, "ball", 2.0, 2.0) + "]"));
  const WorldState s = w.initialState();
  NavigationRequest r;
  r.goals = {{3.2, 2.0, 0.0}};
  r.seed = 3;
  const std::vector<Pose2> a = navigate(w, s, r), b = navigate(w, s, r);
  ASSERT_GE(a.size(), 3u);  // not straight through the ball
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
  EXPECT_EQ(a.front(), s.robot.pose);
  EXPECT_EQ(a.back(), r.goals[0]);
  for (size_t i = 0; i + 1 < a.size(); ++i)
    EXPECT_TRUE(navigationSegmentValid(w, s, a[i], a[i + 1], {}, r.clearance));
  // Allowed to touch the ball, it goes straight.
  r.ignore = {0};
  EXPECT_EQ(navigate(w, s, r).size(), 2u);
}

TEST(Navigate, NoPathToAGoalInsideAWall) {
  const World w = World::fromJson(roomJson("[]"));
  const WorldState s = w.initialState();
  NavigationRequest r;
  r.goals = {{0.05, 2.0, 0.0}};  // on the west wall
  EXPECT_TRUE(navigate(w, s, r).empty());
  EXPECT_TRUE(w.poseBlocked(s, {0.05, 2.0, 0.0}));
  EXPECT_FALSE(navigationValid(w, s, {0.05, 2.0, 0.0}, {}, 0.0));
}
