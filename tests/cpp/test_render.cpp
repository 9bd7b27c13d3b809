#include <gtest/gtest.h>

#include "world/render.h"
#include "scenes.h"

using namespace langrrt;
using namespace langrrt::test;

namespace {
std::array<uint8_t, 3> pixel(const std::vector<uint8_t>& img, int size, int row, int col) {
  const size_t i = (static_cast<size_t>(row) * size + col) * 3;
  return {img[i], img[i + 1], img[i + 2]};
}
}  // namespace

TEST(Render, ObservationShowsAnObjectAheadAtTheTopCentre) {
  // A big red block 1 m ahead of the robot: in the egocentric view it is 16 px above the centre.
  const World w = World::fromJson(roomJson("[" + object(0, "block", 2.0, 2.0, "big", "red") + "]"));
  ObservationSpec spec;
  std::vector<uint8_t> img(64 * 64 * 3);
  renderObservation(w, w.initialState(), spec, img.data());
  const auto red = colorRGB(Color::Red);
  EXPECT_EQ(pixel(img, 64, 32 - 16, 32), (std::array<uint8_t, 3>{red[0], red[1], red[2]}));
  EXPECT_NE(pixel(img, 64, 32 + 16, 32), (std::array<uint8_t, 3>{red[0], red[1], red[2]}));
  // Turn the robot to face +y: the block is now to its right.
  WorldState s = w.initialState();
  s.robot.pose.theta = kPi / 2;
  renderObservation(w, s, spec, img.data());
  EXPECT_EQ(pixel(img, 64, 32, 32 + 16), (std::array<uint8_t, 3>{red[0], red[1], red[2]}));
}

TEST(Render, MapRenderHasTheMapsSize) {
  const World w = World::fromJson(roomJson("[" + object(0, "ball", 2.0, 3.0, "big", "blue") + "]"));
  const Image img = renderMap(w, w.initialState(), 50.0);
  EXPECT_EQ(img.width, 200);
  EXPECT_EQ(img.height, 200);
  // North up: (2, 3) is at column 100, row 50.
  const size_t i = (50 * 200 + 100) * 3;
  const auto blue = colorRGB(Color::Blue);
  EXPECT_EQ(img.rgb[i], blue[0]);
  EXPECT_EQ(img.rgb[i + 2], blue[2]);
}


TEST(Render, SceneRendererPaintsTheSameBytesAsRenderScene) {
  // A room with a door, an obstacle, a cup with its lid and a ball: the renderer copies the fixed
  // part it painted once per door state, and every state's view must be byte for byte renderScene's.
  std::string cup = object(0, "cup", 2.0, 2.0, "big", "blue");
  cup.replace(cup.find(R"("lid": null)"), 11, R"("lid": "on")");
  Json j = roomJson("[" + cup + ", " + object(1, "ball", 2.6, 1.2, "small", "green") + "]");
  j["door"] = Json::parse(R"({"a": [3.95, 2.4], "b": [3.95, 3.1], "button": [3.7, 1.0], "open": false})");
  j["obstacles"] = Json::parse(R"([{"polygon": [[0.5, 0.5], [1.0, 0.5], [1.0, 1.0], [0.5, 1.0]]}])");
  World w = World::fromJson(j);
  SceneSpec spec;
  spec.size = 96;
  spec.px_per_m = 24.0;
  SceneRenderer renderer(w, spec);
  std::vector<WorldState> states{w.initialState()};
  WorldState s = w.initialState();
  s.objects[1].pose = {1.5, 3.0, 0.7};  // a moved ball
  states.push_back(s);
  s.door_open = true;  // the door open: the other fixed part
  states.push_back(s);
  s.objects[0].lid = Lid::Off;  // the lid lying beside its cup
  s.objects[0].lid_pose = {3.0, 3.2, 0.3};
  states.push_back(s);
  s.door_open = false;  // back to the first fixed part, the changes kept
  states.push_back(s);
  std::vector<uint8_t> mine(96 * 96 * 3), theirs(mine.size());
  for (size_t i = 0; i < states.size(); ++i) {
    renderer.render(states[i], mine.data());
    renderScene(w, states[i], spec, theirs.data());
    EXPECT_EQ(mine, theirs) << "state " << i;
  }
  // The states differ from each other, so equal views are not all one picture.
  renderScene(w, states[0], spec, mine.data());
  renderScene(w, states[2], spec, theirs.data());
  EXPECT_NE(mine, theirs);
}
