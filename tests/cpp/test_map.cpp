#include <gtest/gtest.h>

#include "world/errors.h"
#include "scenes.h"

using namespace langrrt;
using namespace langrrt::test;

namespace {
// The message of the InputError that building a World from `j` throws ("" if none).
std::string errorOf(const Json& j) {
  try {
    World w = World::fromJson(j);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Map, RoundTripsThroughJson) {
  const Json j = roomJson("[" + object(0, "block", 2, 2) + "," + object(3, "ball", 3, 1, "big", "blue") + "]");
  const World w = World::fromJson(j);
  const Json back = mapToJson(w.map());
  EXPECT_EQ(World::fromJson(back).map().objects.size(), 2u);
  EXPECT_EQ(mapToJson(World::fromJson(back).map()), back);
  EXPECT_EQ(w.map().indexOf(3), 1);
}

TEST(Map, ErrorsNameTheField) {
  Json j = roomJson("[" + object(0, "block", 2, 2) + "]");
  Json k = j;
  k["objects"][0].erase("color");
  EXPECT_EQ(errorOf(k), "map.objects[0].color: missing field");
  k = j;
  k["objects"][0]["color"] = "teal";
  EXPECT_NE(errorOf(k).find("map.objects[0].color: unknown colour 'teal'"), std::string::npos);
  k = j;
  k["objects"][0]["shape"] = "sphere";
  EXPECT_NE(errorOf(k).find("map.objects[0].shape: unknown shape 'sphere'"), std::string::npos);
  k = j;
  k["objects"][0]["pose"][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(errorOf(k), "map.objects[0].pose[1]: not a finite number");
  k = j;
  k["objects"][0]["pose"] = "here";
  EXPECT_EQ(errorOf(k), "map.objects[0].pose: expected a list, got a string");
  k = j;
  k["objects"].push_back(k["objects"][0]);
  k["objects"][1]["pose"][0] = 3.0;
  EXPECT_EQ(errorOf(k), "map.objects[1].id: duplicate id 0");
  k = j;
  k["objects"][0]["pose"][0] = 3.97;  // on the east wall
  EXPECT_NE(errorOf(k).find("map.objects[0]"), std::string::npos);
  k = j;
  k["objects"][0]["pose"][0] = 6.0;
  EXPECT_EQ(errorOf(k), "map.objects[0]: object lies (partly) outside the map bounds");
  k = j;
  k["walls"][2]["thickness"] = -1;
  EXPECT_EQ(errorOf(k), "map.walls[2].thickness: expected a value in (0, 1]");
  k = j;
  k["robot"]["pose"] = {0.25, 2.0, kPi / 2};  // the palm reaches into the west wall
  EXPECT_NE(errorOf(k).find("map.robot.pose: the robot overlaps map.walls[3]"), std::string::npos);
  k = j;
  k["objects"].push_back(Json::parse(object(1, "ball", 2.05, 2.0)));
  EXPECT_EQ(errorOf(k), "map.objects[1]: object overlaps map.objects[0]");
  k = j;
  k.erase("door");
  EXPECT_EQ(errorOf(k), "map.door: missing field");
  // Static geometry far outside the bounds (found by the fuzz campaign: a door end at 1e300 m
  // reached Box2D as a degenerate polygon and aborted the process).
  k = j;
  k["door"] = Json::parse(R"({"a": [3.95, 1.5], "b": [3.95, 1e300], "button": [3.5, 1.0], "open": false})");
  EXPECT_EQ(errorOf(k), "map.door.b: lies more than 1 m outside the map bounds");
  k = j;
  k["walls"][0]["a"] = {-5.0, 0.05};
  EXPECT_EQ(errorOf(k), "map.walls[0].a: lies more than 1 m outside the map bounds");
  k = j;
  k["obstacles"] = Json::parse(R"([{"polygon": [[1, 1], [2, 1], [2, 1e9]]}])");
  EXPECT_EQ(errorOf(k), "map.obstacles[0].polygon[2]: lies more than 1 m outside the map bounds");
  EXPECT_EQ(errorOf(Json::array()), "map: expected an object, got a array");
}

TEST(Map, CupsAndLidsAreChecked) {
  const std::string cup = R"({"id": 0, "shape": "cup", "color": "green", "size": "big", "pose": [2, 2, 0],
                              "inside": null, "lid": "on"})";
  const std::string in = R"({"id": 1, "shape": "ball", "color": "red", "size": "small", "pose": [2, 2, 0],
                             "inside": 0, "lid": null})";
  EXPECT_EQ(errorOf(roomJson("[" + cup + "," + in + "]")), "");
  Json bad = roomJson("[" + cup + "," + in + "]");
  bad["objects"][1]["lid"] = "on";
  EXPECT_EQ(errorOf(bad), "map.objects[1].lid: only a cup has a lid, this is a ball");
  bad = roomJson("[" + cup + "," + in + "]");
  bad["objects"][1]["inside"] = 7;
  EXPECT_EQ(errorOf(bad), "map.objects[1].inside: no object with id 7");
  bad = roomJson("[" + cup + "," + in + "]");
  bad["objects"][0]["lid"] = "off";
  EXPECT_EQ(errorOf(bad), "map.objects[0].lid_pose: missing field");
}

TEST(State, RoundTripsAndValidates) {
  const World w = World::fromJson(roomJson("[" + object(0, "block", 2, 2) + "]"));
  const WorldState s = w.initialState();
  const Json j = w.stateToJson(s);
  EXPECT_EQ(w.parseState(j), s);
  Json k = j;
  k["objects"][0]["id"] = 5;
  try {
    w.parseState(k);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "state.objects[0].id: no object with id 5 in the map");
  }
  k = j;
  k["robot"]["opening"] = 2.0;
  EXPECT_THROW(w.parseState(k), InputError);
}
