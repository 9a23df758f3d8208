#include "heed/attention/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

// A drive where the head looks straight ahead (yaw 0) for t in [0, 100] and detections are
// placed at bearings that fall in FV, PV or outside.
struct Scene {
  Drive drive;
  Case c;
  void Add(ObjectClass cls, double bearing_deg, double t) {
    Detection d;
    d.t = t;
    d.cls = cls;
    const double r = 10.0;
    d.x_m = r * std::cos(DegToRad(bearing_deg));
    d.y_m = r * std::sin(DegToRad(bearing_deg));
    c.detections.push_back(static_cast<uint32_t>(drive.objects.size()));
    drive.objects.push_back(d);
  }
  Scene() {
    for (int i = 0; i <= 1000; ++i) {
      HeadSample h;
      h.t = i * 0.1;
      h.yaw_deg = 0.0;
      drive.head.push_back(h);
    }
  }
};

// Bearings (at 10 m): FV at 0 deg, PV at 14 deg, unobserved at 30 deg for a vehicle
// (half-width 5.71 deg); for a pedestrian (half-width 1.72 deg) FV 0, PV 10, none 30.
TEST(MetricsTest, PaperTableOneLowAttentionExample) {
  Scene s;
  double t = 1.0;
  for (int i = 0; i < 2; ++i) s.Add(ObjectClass::kVehicle, 14.0, t += 0.1);
  for (int i = 0; i < 29; ++i) s.Add(ObjectClass::kVehicle, 30.0, t += 0.1);
  for (int i = 0; i < 7; ++i) s.Add(ObjectClass::kPedestrian, 0.0, t += 0.1);
  for (int i = 0; i < 7; ++i) s.Add(ObjectClass::kPedestrian, -10.0, t += 0.1);
  for (int i = 0; i < 10; ++i) s.Add(ObjectClass::kPedestrian, 30.0, t += 0.1);
  HeadConditioningOptions ho;
  const auto head = ConditionHeadYaw(s.drive.head, ho);
  const auto m = ComputeCaseMetrics(s.drive, s.c, head, GazeOptions{}).metrics;
  EXPECT_EQ(m.vehicle.n, 31u);
  EXPECT_EQ(m.pedestrian.n, 24u);
  EXPECT_NEAR(m.vehicle.fv(), 0.0, 1e-12);
  EXPECT_NEAR(m.vehicle.pv(), 0.0645, 5e-5);
  EXPECT_NEAR(m.pedestrian.fv(), 0.292, 5e-4);
  EXPECT_NEAR(m.pedestrian.pv(), 0.292, 5e-4);
  // Relative to all 55 detections: 3.64 % and 25.45 %.
  const double all = static_cast<double>(m.vehicle.n + m.pedestrian.n);
  EXPECT_NEAR(100.0 * static_cast<double>(m.vehicle.n_fv + m.vehicle.n_pv) / all, 3.64, 5e-3);
  EXPECT_NEAR(100.0 * static_cast<double>(m.pedestrian.n_fv + m.pedestrian.n_pv) / all, 25.45,
              5e-3);
  EXPECT_NEAR(m.vehicle.observed(), 2.0 / 31.0, 1e-12);
  EXPECT_NEAR(m.vehicle.weighted(), 1.0 / 31.0, 1e-12);
  EXPECT_NEAR(*m.vehicle_share, 31.0 / 55.0, 1e-12);
  EXPECT_NEAR(*m.head_coverage, 1.0, 1e-12);
}

TEST(MetricsTest, NoHeadDataAndOutsideRoiAndUnknown) {
  Scene s;
  s.drive.head.resize(11);  // head data only for t in [0, 1]
  s.Add(ObjectClass::kVehicle, 0.0, 0.5);     // with head data, FV
  s.Add(ObjectClass::kVehicle, 0.0, 50.0);    // no head data
  s.Add(ObjectClass::kPedestrian, 0.0, 60.0); // no head data
  s.Add(ObjectClass::kVehicle, 60.0, 0.6);    // outside the 45 deg ROI
  s.Add(ObjectClass::kUnknown, 0.0, 0.7);     // ignored
  s.Add(ObjectClass::kCyclist, 0.0, 0.8);     // counted with pedestrians
  const auto head = ConditionHeadYaw(s.drive.head, HeadConditioningOptions{});
  auto r = ComputeCaseMetrics(s.drive, s.c, head, GazeOptions{}, true);
  const auto& m = r.metrics;
  EXPECT_EQ(m.vehicle.n, 1u);
  EXPECT_EQ(m.vehicle.n_nohead, 1u);
  EXPECT_EQ(m.pedestrian.n, 1u);
  EXPECT_EQ(m.pedestrian.n_nohead, 1u);
  EXPECT_EQ(m.n_unknown, 1u);
  EXPECT_EQ(m.n_detections, 6u);
  EXPECT_NEAR(*m.head_coverage, 0.5, 1e-12);
  EXPECT_NEAR(*m.vehicle_share, 0.5, 1e-12);
  ASSERT_EQ(r.detections.size(), 6u);
  EXPECT_EQ(r.detections[0].zone, GazeZone::kFocus);
  EXPECT_FALSE(r.detections[3].in_roi);
  GazeOptions separate;
  separate.cyclists_as_pedestrians = false;
  EXPECT_EQ(ComputeCaseMetrics(s.drive, s.c, head, separate).metrics.pedestrian.n, 0u);
}

TEST(MetricsTest, EmptyCaseHasUndefinedShares) {
  Scene s;
  const auto head = ConditionHeadYaw(s.drive.head, HeadConditioningOptions{});
  const auto m = ComputeCaseMetrics(s.drive, s.c, head, GazeOptions{}).metrics;
  EXPECT_FALSE(m.vehicle_share.has_value());
  EXPECT_FALSE(m.head_coverage.has_value());
  EXPECT_EQ(m.vehicle.fv(), 0.0);
}

}  // namespace
}  // namespace heed::attention
