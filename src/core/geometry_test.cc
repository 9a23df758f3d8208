#include "heed/core/geometry.h"

#include <gtest/gtest.h>

#include <cmath>

#include "heed/core/drive.h"

namespace heed {
namespace {

const Polygon kSquare{{{0, 0}, {10, 0}, {10, 10}, {0, 10}}};

TEST(GeometryTest, PointInSquare) {
  EXPECT_TRUE(PointInPolygon(kSquare, {5, 5}));
  EXPECT_FALSE(PointInPolygon(kSquare, {15, 5}));
  EXPECT_FALSE(PointInPolygon(kSquare, {-0.001, 5}));
  EXPECT_FALSE(PointInPolygon(kSquare, {5, 10.001}));
}

TEST(GeometryTest, BoundaryCountsAsInside) {
  EXPECT_TRUE(PointInPolygon(kSquare, {0, 5}));    // left edge
  EXPECT_TRUE(PointInPolygon(kSquare, {10, 5}));   // right edge
  EXPECT_TRUE(PointInPolygon(kSquare, {5, 0}));    // bottom edge
  EXPECT_TRUE(PointInPolygon(kSquare, {5, 10}));   // top edge
  EXPECT_TRUE(PointInPolygon(kSquare, {0, 0}));    // vertex
  EXPECT_TRUE(PointInPolygon(kSquare, {10, 10}));  // vertex
}

TEST(GeometryTest, ConcavePolygonEvenOdd) {
  // A U shape: the notch between the arms is outside.
  const Polygon u{{{0, 0}, {9, 0}, {9, 9}, {6, 9}, {6, 3}, {3, 3}, {3, 9}, {0, 9}}};
  EXPECT_TRUE(PointInPolygon(u, {1.5, 6}));
  EXPECT_TRUE(PointInPolygon(u, {7.5, 6}));
  EXPECT_FALSE(PointInPolygon(u, {4.5, 6}));
  EXPECT_TRUE(PointInPolygon(u, {4.5, 1.5}));
  EXPECT_TRUE(PointInPolygon(u, {4.5, 3}));  // on the notch's floor edge
  // A ray through a vertex must not double count: y = 9 hits vertices.
  EXPECT_FALSE(PointInPolygon(u, {-1, 9}));
  EXPECT_TRUE(PointInPolygon(u, {1, 9}));
}

TEST(GeometryTest, DegeneratePolygonContainsNothing) {
  EXPECT_FALSE(PointInPolygon(Polygon{{{0, 0}, {1, 1}}}, {0.5, 0.5}));
  EXPECT_FALSE(PointInPolygon(Polygon{}, {0, 0}));
}

TEST(GeometryTest, SiteWithHole) {
  Site s;
  s.rings = {kSquare, Polygon{{{4, 4}, {6, 4}, {6, 6}, {4, 6}}}};
  s.bounds = BoundingBox(kSquare);
  EXPECT_TRUE(PointInSite(s, {2, 2}));
  EXPECT_FALSE(PointInSite(s, {5, 5}));   // in the hole
  EXPECT_TRUE(PointInSite(s, {4, 5}));    // on the hole's boundary
  EXPECT_FALSE(PointInSite(s, {11, 5}));  // outside the bounds
}

TEST(GeometryTest, BoundingBox) {
  const Box2 b = BoundingBox(Polygon{{{-1, 2}, {3, -4}, {0, 7}}});
  EXPECT_EQ(b.min_x, -1);
  EXPECT_EQ(b.max_x, 3);
  EXPECT_EQ(b.min_y, -4);
  EXPECT_EQ(b.max_y, 7);
}

TEST(MapVehicleTransform, KnownAnswerAndRoundTrip) {
  const EgoPose pose{.t = 0, .x_m = 10, .y_m = -4, .heading_rad = M_PI / 2};
  // Heading north: a point 3 m ahead and 1 m left of the car is 1 m west, 3 m north of it.
  const Vec2 m = MapFromVehicle(pose, {3, 1});
  EXPECT_NEAR(m.x, 9, 1e-12);
  EXPECT_NEAR(m.y, -1, 1e-12);
  const Vec2 back = VehicleFromMap(pose, m);
  EXPECT_NEAR(back.x, 3, 1e-12);
  EXPECT_NEAR(back.y, 1, 1e-12);
}

}  // namespace
}  // namespace heed
