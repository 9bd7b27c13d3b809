// The scene features' geometry (features/scene_window.h): the window a change reaches for a
// "crop" CNN, and the distinct windows of a "windows" CNN.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <set>

#include "features/scene_window.h"
#include "world/errors.h"

using namespace langrrt;

namespace {
/// The patch CNN's reach (python/langrrt/models/cnn.py: SceneCNN.GEOMETRY).
const SceneReach kPatchReach{8, 15, 12, 2};
/// The sparse detector's windows (SparseDetectorCNN.GEOMETRY).
const WindowGeometry kSparseWindows{8, 3, 128};
}  // namespace

TEST(SceneWindow, EqualViewsHaveNoWindowAndOnePixelReachesItsReceptiveField) {
  const int size = 256, grid = 32;
  std::vector<uint8_t> a(size * size * 3, 200), b = a;
  EXPECT_FALSE(sceneWindow(a.data(), b.data(), size, grid, kPatchReach).has_value());
  b[(100 * size + 40) * 3 + 1] = 7;  // one pixel: row 100, column 40
  const auto w = sceneWindow(a.data(), b.data(), size, grid, kPatchReach);
  ASSERT_TRUE(w.has_value());
  // Cell i reads rows 8i-12 .. 8i+15: row 100 reaches cells 11 (76..103) to 14 (100..127).
  EXPECT_EQ(w->i0, 11);
  EXPECT_EQ(w->i1, 14);
  EXPECT_EQ(w->j0, 4);  // column 40: cells 4 (20..47) to 6 (36..63)
  EXPECT_EQ(w->j1, 6);
  EXPECT_EQ(w->a0, 9);  // the halo of two cells
  EXPECT_EQ(w->b1, 8);
  EXPECT_FALSE(w->whole);
  EXPECT_EQ(w->y0(kPatchReach), 72);
  EXPECT_EQ(w->x1(kPatchReach), 72);
}

TEST(SceneWindow, ChangesAcrossTheViewRecomputeTheWhole) {
  const int size = 256, grid = 32;
  std::vector<uint8_t> a(size * size * 3, 200), b = a;
  b[0] = 1;
  b[b.size() - 1] = 1;  // opposite corners
  const auto w = sceneWindow(a.data(), b.data(), size, grid, kPatchReach);
  ASSERT_TRUE(w.has_value());
  EXPECT_EQ(w->i0, 0);
  EXPECT_EQ(w->i1, grid - 1);
  EXPECT_TRUE(w->whole);
}

TEST(WindowCache, AUniformViewHasOneWindowPerBorderClassAndPadsWithThePadValue) {
  const int size = 64;  // an 8 x 8 grid
  std::vector<uint8_t> view(size * size * 3, 200);
  WindowCache cache(kSparseWindows, size);
  std::vector<int32_t> cells;
  EXPECT_EQ(cache.add(view.data(), cells), 9);  // four corners, four edges, the inside
  ASSERT_EQ(cells.size(), 64u);
  std::set<int64_t> borders;
  for (int r = 0; r < cache.rows(); ++r) borders.insert(cache.border(r));
  EXPECT_EQ(borders.size(), 9u);
  EXPECT_EQ(cells[0], 0);
  EXPECT_EQ(cache.border(cells[0]), 0);           // top left
  EXPECT_EQ(cache.border(cells[9]), 4);           // inside
  EXPECT_EQ(cache.border(cells[63]), 8);          // bottom right
  EXPECT_EQ(cells[9], cells[54]);                 // two inside cells: one window
  const uint8_t* w = cache.window(cells[0]);      // the top-left window: 3 rows and columns of padding
  const int s = cache.side();
  EXPECT_EQ(s, 14);
  EXPECT_EQ(w[0], 128);
  EXPECT_EQ(w[3 * s + 3], 200);
  EXPECT_EQ(w[2 * s + 3], 128);
  // The same view again adds nothing.
  std::vector<int32_t> again;
  EXPECT_EQ(cache.add(view.data(), again), 0);
  EXPECT_EQ(again, cells);
}

TEST(WindowCache, OnePixelChangesOnlyTheWindowsThatHoldIt) {
  const int size = 64;
  std::vector<uint8_t> view(size * size * 3, 200);
  WindowCache cache(kSparseWindows, size);
  std::vector<int32_t> before, after;
  cache.add(view.data(), before);
  view[(20 * size + 28) * 3 + 2] = 7;  // row 20, column 28: cell (2, 3), more than 3 px from its neighbours
  const int added = cache.add(view.data(), after);
  EXPECT_EQ(added, 1);
  int changed = 0;
  for (size_t k = 0; k < after.size(); ++k) changed += after[k] != before[k];
  EXPECT_EQ(changed, 1);
  EXPECT_NE(after[2 * 8 + 3], before[2 * 8 + 3]);
  const uint8_t* w = cache.window(after[2 * 8 + 3]);  // channels first: blue plane, row 20 - 16 + 3, column 28 - 24 + 3
  EXPECT_EQ(w[(2 * 14 + 7) * 14 + 7], 7);
  // A pixel on a cell's edge is in its neighbours' halos too.
  view[(16 * size + 28) * 3] = 9;  // row 16: the first row of cell row 2, within the halo of row 1
  EXPECT_EQ(cache.add(view.data(), after), 2);
}

TEST(WindowCache, FromAnEarlierViewItGivesTheRowsOfAWholeAddInTheSameOrder) {
  const int size = 64;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pixel(0, size - 1), value(0, 3);
  std::vector<uint8_t> view(size * size * 3, 200);
  WindowCache whole(kSparseWindows, size), incremental(kSparseWindows, size);
  std::vector<int32_t> a, b, previous;
  whole.add(view.data(), a);
  incremental.add(view.data(), previous);
  std::vector<uint8_t> before = view;
  EXPECT_EQ(incremental.add(view.data(), b, before.data(), previous), -1);  // the same view
  for (int round = 0; round < 200; ++round) {
    // A small blob somewhere, edges and corners included (the halo reaches past the view).
    const int y = pixel(rng), x = pixel(rng), v = value(rng);
    for (int dy = 0; dy < 3; ++dy)
      for (int dx = 0; dx < 3; ++dx)
        if (y + dy < size && x + dx < size) view[((y + dy) * size + x + dx) * 3 + (round % 3)] = 50 * v;
    const int added_whole = whole.add(view.data(), a);
    const int added = incremental.add(view.data(), b, before.data(), previous);
    ASSERT_EQ(std::max(added, 0), added_whole) << round;
    if (added >= 0) {
      ASSERT_EQ(a, b) << round;
      previous = b;
    } else {
      ASSERT_EQ(a, previous) << round;
    }
    ASSERT_EQ(whole.rows(), incremental.rows());
    for (int r = 0; r < whole.rows(); ++r)
      ASSERT_EQ(std::memcmp(whole.window(r), incremental.window(r), 3 * 14 * 14), 0);
    before = view;
  }
}

TEST(WindowCache, RefusesAViewThatIsNotWholeCells) {
  EXPECT_THROW(WindowCache(kSparseWindows, 60), InputError);
}
