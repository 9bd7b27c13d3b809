#include <gtest/gtest.h>

#include "world/geometry.h"
#include "world/shapes.h"

using namespace langrrt;

TEST(Geometry, WrapAngleStaysInHalfOpenInterval) {
  EXPECT_DOUBLE_EQ(wrapAngle(0.5), 0.5);
  EXPECT_NEAR(wrapAngle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(-3.5 * kPi), 0.5 * kPi, 1e-12);
}

TEST(Geometry, ComposeWithInverseIsIdentity) {
  const Pose2 a{1.5, -0.3, 2.1};
  const Pose2 id = a.compose(a.inverse());
  EXPECT_NEAR(id.x, 0, 1e-12);
  EXPECT_NEAR(id.y, 0, 1e-12);
  EXPECT_NEAR(id.theta, 0, 1e-12);
  const Vec2 p{0.3, 0.7};
  const Vec2 q = a.inverseApply(a.apply(p));
  EXPECT_NEAR(q.x, p.x, 1e-12);
  EXPECT_NEAR(q.y, p.y, 1e-12);
}

TEST(Geometry, SeparatingAxisDetectsOverlapAndGap) {
  const Polygon a = orientedBox({0, 0}, 1, 1, 0);
  EXPECT_TRUE(convexOverlap(a, orientedBox({0.9, 0}, 1, 1, 0)));
  EXPECT_FALSE(convexOverlap(a, orientedBox({1.1, 0}, 1, 1, 0)));
  // Rotated 45 degrees, the corner reaches 0.707: overlaps at 1.2, not at 1.25.
  EXPECT_TRUE(convexOverlap(a, orientedBox({1.2, 0}, 1, 1, kPi / 4)));
  EXPECT_FALSE(convexOverlap(a, orientedBox({1.25, 0}, 1, 1, kPi / 4)));
  EXPECT_NEAR(convexDistance(a, orientedBox({1.5, 0}, 1, 1, 0)), 0.5, 1e-12);
  EXPECT_NEAR(overlapDepth(a, orientedBox({0.9, 0}, 1, 1, 0)), 0.1, 1e-12);
}

TEST(Geometry, ConvexityAndWinding) {
  Polygon cw = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  EXPECT_LT(signedArea(cw), 0);
  EXPECT_GT(signedArea(counterClockwise(cw)), 0);
  EXPECT_TRUE(isConvex(cw));
  EXPECT_FALSE(isConvex({{0, 0}, {2, 0}, {1, 0.3}, {2, 2}, {0, 2}}));
}

TEST(Shapes, TableMatchesTheLexiconAndIsConsistent) {
  const char* names[] = {"block", "cup", "ball", "triangle", "quadrilateral", "house", "cart"};
  for (int i = 0; i < kNumShapes; ++i) {
    const Shape s = static_cast<Shape>(i);
    EXPECT_STREQ(shapeName(s), names[i]);
    EXPECT_EQ(parseShape(names[i]), s);
    const ShapeInfo& info = shapeInfo(s);
    EXPECT_FALSE(info.fixed && info.pushable) << names[i];
    EXPECT_LT(info.small_size, info.big_size) << names[i];
    for (Size z : {Size::Small, Size::Big}) {
      const Polygon& p = localFootprint(s, z);
      EXPECT_TRUE(isConvex(p)) << names[i];
      EXPECT_GT(signedArea(p), 0) << names[i];
      EXPECT_LE(p.size(), 16u);
    }
  }
  EXPECT_FALSE(parseShape("sphere"));
  EXPECT_FALSE(shapeInfo(Shape::House).graspable);
  EXPECT_TRUE(shapeInfo(Shape::House).fixed);
  EXPECT_TRUE(shapeInfo(Shape::Cart).pushable);
  EXPECT_FALSE(shapeInfo(Shape::Cart).graspable);
  EXPECT_EQ(parseColor("orange"), Color::Orange);
  EXPECT_FALSE(parseColor("teal"));
}
