#include <gtest/gtest.h>

#include <cmath>

#include "world/errors.h"
#include "scenes.h"

using namespace langrrt;
using namespace langrrt::test;

namespace {
const Move kForward{0.1, 0.0, 0.0, Gripper::Keep};
const Move kClose{0.0, 0.0, 0.0, Gripper::Close};
const Move kOpen{0.0, 0.0, 0.0, Gripper::Open};

bool robotClear(const World& w, const WorldState& s) { return !w.robotBlocked(s.robot.pose, s.robot.opening, s.door_open); }
}  // namespace

TEST(World, WallsStopTheRobotAndAnInvalidMoveChangesNothing) {
  const World w = World::fromJson(roomJson());
  WorldState s = w.initialState();
  int moves = 0;
  while (moves < 100) {
    Outcome why = Outcome::Ok;
    auto next = w.extend(s, kForward, &why);
    if (!next) {
      EXPECT_EQ(why, Outcome::RobotBlocked);
      break;
    }
    s = *next;
    ++moves;
    ASSERT_TRUE(robotClear(w, s));
  }
  // From x = 1 the fingertips (0.22 ahead) meet the east wall's face at 3.9 after ~26 moves.
  EXPECT_EQ(moves, 26);
  EXPECT_LT(s.robot.pose.x + kFingerLength, 3.9);
  EXPECT_GT(s.robot.pose.x + kFingerLength, 3.8);
}

TEST(World, ObstaclesStopTheRobot) {
  Json j = roomJson();
  j["obstacles"] = Json::parse(R"([{"polygon": [[2.0, 1.5], [2.5, 1.5], [2.5, 2.5], [2.0, 2.5]]}])");
  const World w = World::fromJson(j);
  WorldState s = w.initialState();
  EXPECT_FALSE(repeat(w, s, kForward, 20));
  EXPECT_LT(s.robot.pose.x + kFingerLength, 2.0);
  EXPECT_GT(s.robot.pose.x + kFingerLength, 1.9);
}

TEST(World, PushingMovesABlockAndNeverHoldsIt) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 1.6, 2.0) + "]"));
  WorldState s = w.initialState();
  ASSERT_TRUE(repeat(w, s, kForward, 10));
  // The block slides between the fingers until the palm meets it (after 0.51 m), then moves
  // with the palm for the rest of the robot's 1 m.
  const double moved = s.objects[0].pose.x - 1.6;
  EXPECT_NEAR(moved, 1.0 - 0.51, 0.03);
  EXPECT_NEAR(s.objects[0].pose.y, 2.0, 0.02);
  EXPECT_EQ(s.robot.holding, -1);
}

TEST(World, AnUntouchedObjectKeepsItsExactPose) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 3.0, 3.3) + "]"));
  WorldState s = w.initialState();
  ASSERT_TRUE(repeat(w, s, kForward, 5));
  EXPECT_EQ(s.objects[0].pose, w.initialState().objects[0].pose);
}

TEST(World, GraspCarryRelease) {
  const World w = World::fromJson(roomJson("[" + object(0, "ball", 1.11, 2.0) + "]"));
  WorldState s = w.initialState();
  auto held = w.extend(s, kClose);
  ASSERT_TRUE(held);
  EXPECT_EQ(held->robot.holding, 0);
  EXPECT_NEAR(held->robot.opening, 0.18 + 2 * kGraspClearance, 1e-9);
  s = *held;
  // Carry: turn and drive; the ball keeps its place between the fingers.
  ASSERT_TRUE(repeat(w, s, Move{0.1, 0.05, 0.3, Gripper::Keep}, 6));
  const Vec2 rel = s.robot.pose.inverseApply({s.objects[0].pose.x, s.objects[0].pose.y});
  EXPECT_NEAR(rel.x, 0.11, 1e-9);
  EXPECT_NEAR(rel.y, 0.0, 1e-9);
  const Pose2 dropped = s.objects[0].pose;
  auto released = w.extend(s, kOpen);
  ASSERT_TRUE(released);
  EXPECT_EQ(released->robot.holding, -1);
  EXPECT_DOUBLE_EQ(released->robot.opening, kMaxOpening);
  s = *released;
  ASSERT_TRUE(repeat(w, s, Move{-0.1, 0.0, 0.0, Gripper::Keep}, 3));
  EXPECT_EQ(s.objects[0].pose, dropped);  // left behind
}

TEST(World, ClosingOnNothingHoldsNothingAndABigCartDoesNotFit) {
  const World w = World::fromJson(roomJson("[" + object(0, "cart", 1.5, 2.0, "small", "blue") + "]"));
  WorldState s = w.initialState();
  auto closed = w.extend(s, kClose);
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->robot.holding, -1);
  EXPECT_DOUBLE_EQ(closed->robot.opening, kMinOpening);
  // Drive into the cart: it is pushed, never grasped.
  ASSERT_TRUE(repeat(w, s, kForward, 5));
  EXPECT_GT(s.objects[0].pose.x, 1.55);
  auto again = w.extend(s, kClose);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->robot.holding, -1);
}

TEST(World, AHouseIsFixed) {
  const World w = World::fromJson(roomJson("[" + object(0, "house", 1.8, 2.0, "small", "yellow") + "]"));
  WorldState s = w.initialState();
  EXPECT_FALSE(repeat(w, s, kForward, 10));
  EXPECT_EQ(s.objects[0].pose, w.initialState().objects[0].pose);
}

TEST(World, PushingAnObjectIntoAWallIsInvalid) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 3.6, 2.0) + "]"));
  WorldState s = w.initialState();
  Outcome why = Outcome::Ok;
  for (int i = 0; i < 40; ++i) {
    auto next = w.extend(s, kForward, &why);
    if (!next) break;
    s = *next;
  }
  EXPECT_TRUE(why == Outcome::ObjectBlocked || why == Outcome::RobotBlocked);
  EXPECT_LT(s.objects[0].pose.x + 0.09, 3.9 + physicsParams().penetration_tolerance);
}

TEST(World, WhatIsHeldCannotGoThroughWalls) {
  // A big ball protrudes past the fingertips (0.11 + 0.15 > 0.22), so it reaches the wall first.
  const World w = World::fromJson(roomJson("[" + object(0, "ball", 1.11, 2.0, "big") + "]"));
  WorldState s = *w.extend(w.initialState(), kClose);
  ASSERT_EQ(s.robot.holding, 0);
  Outcome why = Outcome::Ok;
  for (int i = 0; i < 40; ++i) {
    auto next = w.extend(s, kForward, &why);
    if (!next) break;
    s = *next;
  }
  EXPECT_EQ(why, Outcome::HeldBlocked);
}

TEST(World, TheDoorOpensOnlyAfterTheButtonIsTouched) {
  // A wall at x = 3 with a door from y = 1.6 to 2.4, the button on the wall at y = 1.2.
  Json j = roomJson();
  j["bounds"] = {0, 0, 5, 4};
  j["walls"] = Json::parse(R"([{"a": [3, 0], "b": [3, 1.6], "thickness": 0.1},
                              {"a": [3, 2.4], "b": [3, 4], "thickness": 0.1}])");
  j["door"] = Json::parse(R"({"a": [3, 1.6], "b": [3, 2.4], "button": [2.9, 1.2], "open": false})");
  const World w = World::fromJson(j);
  WorldState s = w.initialState();
  EXPECT_FALSE(repeat(w, s, kForward, 30));  // the closed door stops it
  EXPECT_FALSE(s.door_open);
  EXPECT_LT(s.robot.pose.x, 3.0);
  // Back off, slide over to the button, and press it.
  ASSERT_TRUE(repeat(w, s, Move{-0.1, 0.0, 0.0, Gripper::Keep}, 3));
  WorldState t = s;
  ASSERT_TRUE(repeat(w, t, Move{0.0, -0.1, 0.0, Gripper::Keep}, 8));
  EXPECT_FALSE(t.door_open);
  ASSERT_FALSE(repeat(w, t, Move{0.05, 0.0, 0.0, Gripper::Keep}, 20));  // the fingers close around the button
  EXPECT_TRUE(t.door_open);
  // Back to the doorway and through.
  ASSERT_TRUE(repeat(w, t, Move{-0.1, 0.0, 0.0, Gripper::Keep}, 3));
  ASSERT_TRUE(repeat(w, t, Move{0.0, 0.1, 0.0, Gripper::Keep}, 8));
  ASSERT_TRUE(repeat(w, t, kForward, 12));
  EXPECT_GT(t.robot.pose.x, 3.3);
}

TEST(World, ALidKeepsTheObjectInItsCupUntilItIsRemoved) {
  const std::string cup = R"({"id": 0, "shape": "cup", "color": "green", "size": "big", "pose": [1.11, 2, 0],
                              "inside": null, "lid": "on"})";
  const std::string in = R"({"id": 1, "shape": "ball", "color": "red", "size": "small", "pose": [1.11, 2, 0],
                             "inside": 0, "lid": null})";
  const World w = World::fromJson(roomJson("[" + cup + "," + in + "]"));
  WorldState s = *w.extend(w.initialState(), kClose);
  EXPECT_EQ(s.robot.holding, 0);
  EXPECT_TRUE(s.robot.holding_lid);   // the fingers closed on the lid
  EXPECT_EQ(s.objects[1].inside, 0);  // the ball stays in the cup
  EXPECT_EQ(s.objects[0].lid, Lid::Off);
  // Carry the lid away and put it down.
  ASSERT_TRUE(repeat(w, s, Move{0.0, 0.1, 0.0, Gripper::Keep}, 6));
  EXPECT_EQ(s.objects[0].pose, w.initialState().objects[0].pose);  // the cup stayed
  EXPECT_GT(s.objects[0].lid_pose.y, 2.5);
  s = *w.extend(s, kOpen);
  // Back away from the lid (sliding sideways would drag it along between the open fingers).
  ASSERT_TRUE(repeat(w, s, Move{-0.1, 0.0, 0.0, Gripper::Keep}, 4));
  ASSERT_TRUE(repeat(w, s, Move{0.0, -0.1, 0.0, Gripper::Keep}, 6));
  ASSERT_TRUE(repeat(w, s, Move{0.1, 0.0, 0.0, Gripper::Keep}, 4));
  // Now the fingers reach into the open cup and take the ball out.
  s = *w.extend(s, kClose);
  EXPECT_EQ(s.robot.holding, 1);
  EXPECT_EQ(s.objects[1].inside, -1);
  ASSERT_TRUE(repeat(w, s, Move{-0.1, 0.0, 0.0, Gripper::Keep}, 3));
  EXPECT_LT(s.objects[1].pose.x, 1.11 - 0.25);
}

TEST(World, ExtensionIsDeterministicBitForBit) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 1.5, 2.17) + "," +
                                           object(1, "triangle", 1.75, 1.8, "big", "blue") + "]"));
  WorldState s = w.initialState();
  ASSERT_TRUE(repeat(w, s, Move{0.1, 0.0, 0.05, Gripper::Keep}, 2));
  const Move m{0.12, 0.03, 0.2, Gripper::Keep};
  const auto first = w.extend(s, m);
  ASSERT_TRUE(first);
  EXPECT_NE(first->objects[0].pose, s.objects[0].pose);  // this move really pushes
  // Other extensions in between, then the same one again.
  WorldState other = s;
  repeat(w, other, Move{0.1, -0.05, -0.3, Gripper::Keep}, 5);
  const auto second = w.extend(s, m);
  ASSERT_TRUE(second);
  EXPECT_EQ(*first, *second);
  // Save/restore through JSON is exact.
  const WorldState restored = w.parseState(w.stateToJson(*first));
  EXPECT_EQ(restored, *first);
  EXPECT_EQ(*w.extend(restored, m), *w.extend(*first, m));
}

TEST(World, MovesOutsideTheStepBoundsAreErrors) {
  const World w = World::fromJson(roomJson());
  EXPECT_THROW(w.extend(w.initialState(), Move{0.2, 0.0, 0.0, Gripper::Keep}), InputError);
  EXPECT_THROW(w.extend(w.initialState(), Move{0.0, 0.0, 1.0, Gripper::Keep}), InputError);
  EXPECT_THROW(w.extend(w.initialState(), Move{NAN, 0.0, 0.0, Gripper::Keep}), InputError);
}
