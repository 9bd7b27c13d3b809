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

