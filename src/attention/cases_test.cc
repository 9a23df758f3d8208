#include "heed/attention/cases.h"

#include <gtest/gtest.h>

namespace heed::attention {
namespace {

// The ego drives along x at 1 m/s from x = 0 (t = 0) to x = 100 (t = 100), samples every 1 s.
Drive StraightDrive() {
  Drive d;
  d.meta.drive = "run";
  d.meta.driver = "A";
  for (int i = 0; i <= 100; ++i) d.ego.push_back({static_cast<double>(i), static_cast<double>(i), 0.0, 0.0, 1.0});
  for (int i = 0; i <= 1000; ++i) d.head.push_back({i * 0.1, 0.0, kNaN, kNaN, 1.0});
  for (int i = 0; i < 1000; ++i) {
    Detection det;
    det.t = i * 0.1 + 0.05;
    det.cls = ObjectClass::kVehicle;
    d.objects.push_back(det);
  }
  return d;
}

Site Box(const std::string& name, double x0, double x1) {
  Site s;
  s.name = name;
  s.rings.push_back(Polygon{{{x0, -5}, {x1, -5}, {x1, 5}, {x0, 5}}});
  s.bounds = BoundingBox(s.rings[0]);
  return s;
}

TEST(CasesTest, EgoInterpolation) {
  const Drive d = StraightDrive();
  EXPECT_NEAR(EgoPositionAt(d.ego, 10.25)->x, 10.25, 1e-12);
  EXPECT_NEAR(EgoPositionAt(d.ego, 100.0)->x, 100.0, 1e-12);
  EXPECT_FALSE(EgoPositionAt(d.ego, 100.01));  // no extrapolation
  EXPECT_FALSE(EgoPositionAt(d.ego, -0.01));
}

TEST(CasesTest, WholeLapWithoutSites) {
  const Drive d = StraightDrive();
  const auto cases = SplitCases(d, {});
  ASSERT_EQ(cases.size(), 1u);
  EXPECT_EQ(cases[0].id, "run/lap1/all");
  EXPECT_EQ(cases[0].driver, "A");
  EXPECT_EQ(cases[0].detections.size(), 1000u);
  EXPECT_EQ(cases[0].t_start, 0.0);
  EXPECT_EQ(cases[0].t_end, 100.0);
}

TEST(CasesTest, SitesAndLaps) {
  Drive d = StraightDrive();
  d.meta.laps = {{1, 0.0, 50.0}, {2, 50.0, 100.0}};
  // Site "a" spans x in [20, 30] (lap 1 only); "b" spans [45, 55] (both laps); "c" is never
  // reached.
  const auto cases = SplitCases(d, {Box("a", 20, 30), Box("b", 45, 55), Box("c", 500, 600)});
  ASSERT_EQ(cases.size(), 3u);
  EXPECT_EQ(cases[0].id, "run/lap1/a");
  EXPECT_EQ(cases[1].id, "run/lap1/b");
  EXPECT_EQ(cases[2].id, "run/lap2/b");
  EXPECT_EQ(cases[0].t_start, 20.0);  // boundary points count as inside
  EXPECT_EQ(cases[0].t_end, 30.0);
  // Detections at t = 20.05 ... 29.95: 100 of them (ego x = t).
  EXPECT_EQ(cases[0].detections.size(), 100u);
  // Site b in lap 1: t in [45, 50) -> detections 45.05 ... 49.95; lap 2: [50, 55].
  EXPECT_EQ(cases[1].detections.size(), 50u);
  EXPECT_EQ(cases[2].detections.size(), 50u);
  EXPECT_EQ(cases[1].t_end, 49.0);  // the last ego sample inside lap 1
  EXPECT_EQ(cases[2].t_start, 50.0);
  // Head samples at 0.1 s: x in [20, 30] -> 101 samples.
  EXPECT_EQ(cases[0].n_head_samples, 101u);
}

TEST(CasesTest, PassingASiteTwiceIsOneCase) {
  Drive d;
  d.meta.drive = "loop";
  // Out and back: x goes 0 -> 10 -> 0 over 20 s.
  for (int i = 0; i <= 20; ++i) {
    const double x = i <= 10 ? i : 20 - i;
    d.ego.push_back({static_cast<double>(i), x, 0.0, 0.0, 1.0});
  }
  const auto cases = SplitCases(d, {Box("s", 1, 2)});
  ASSERT_EQ(cases.size(), 1u);
  EXPECT_EQ(cases[0].t_start, 1.0);
  EXPECT_EQ(cases[0].t_end, 19.0);
}

TEST(CasesTest, RowsOutsideEveryLapBelongToNoCase) {
  Drive d = StraightDrive();
  d.meta.laps = {{3, 10.0, 20.0}};
  const auto cases = SplitCases(d, {});
  ASSERT_EQ(cases.size(), 1u);
  EXPECT_EQ(cases[0].id, "run/lap3/all");
  EXPECT_EQ(cases[0].detections.size(), 100u);
}

}  // namespace
}  // namespace heed::attention
