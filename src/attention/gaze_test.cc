#include "heed/attention/gaze.h"

#include <gtest/gtest.h>

#include <cmath>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

Detection Det(ObjectClass c, double x, double y) {
  Detection d;
  d.cls = c;
  d.x_m = x;
  d.y_m = y;
  return d;
}

TEST(GazeTest, RoiBounds) {
  const GazeOptions o;
  const Vec2 eye{0, 0};
  EXPECT_TRUE(InRoi(Det(ObjectClass::kVehicle, 15.0, 0), eye, o));
  EXPECT_FALSE(InRoi(Det(ObjectClass::kVehicle, 15.01, 0), eye, o));
  EXPECT_FALSE(InRoi(Det(ObjectClass::kVehicle, 0.0, 0), eye, o));
  EXPECT_TRUE(InRoi(Det(ObjectClass::kVehicle, 12.0, 10.0), eye, o));
  EXPECT_FALSE(InRoi(Det(ObjectClass::kVehicle, 12.0, -10.01), eye, o));
  EXPECT_TRUE(InRoi(Det(ObjectClass::kVehicle, 5.0, 4.99), eye, o));   // 44.9 deg
  EXPECT_FALSE(InRoi(Det(ObjectClass::kVehicle, 5.0, 5.01), eye, o));  // 45.06 deg
  // The bearing is measured from the eye point.
  EXPECT_FALSE(InRoi(Det(ObjectClass::kVehicle, 5.0, 4.0), {1.5, -0.5}, o));
}

TEST(GazeTest, AngularExtent) {
  const GazeOptions o;
  auto a = ComputeAngles(Det(ObjectClass::kVehicle, 10, 0), {0, 0}, o);
  EXPECT_NEAR(a.half_width_rad, std::atan(0.1), 1e-12);  // default vehicle radius 1 m
  a = ComputeAngles(Det(ObjectClass::kPedestrian, 3, 4), {0, 0}, o);
  EXPECT_NEAR(a.distance_m, 5.0, 1e-12);
  EXPECT_NEAR(a.half_width_rad, std::atan(0.3 / 5.0), 1e-12);
  a = ComputeAngles(Det(ObjectClass::kCyclist, 6, 0), {0, 0}, o);
  EXPECT_NEAR(a.half_width_rad, std::atan(0.1), 1e-12);
  Detection sized = Det(ObjectClass::kVehicle, 6, 0);
  sized.width_m = 2.0;
  sized.length_m = 4.0;  // r = 1.5
  EXPECT_NEAR(ComputeAngles(sized, {0, 0}, o).half_width_rad, std::atan(0.25), 1e-12);
  sized.length_m = kNaN;  // both needed, else the class default
  EXPECT_NEAR(ComputeAngles(sized, {0, 0}, o).half_width_rad, std::atan(1.0 / 6.0), 1e-12);
  // Inside the object's radius: 90 deg.
  EXPECT_NEAR(ComputeAngles(Det(ObjectClass::kVehicle, 0.5, 0), {0, 0}, o).half_width_rad, kPi / 2,
              1e-12);
}

TEST(GazeTest, FocusAndPeripheralZones) {
  const GazeOptions o;
  // Vehicle at 10 m straight ahead: half-width 5.71 deg.
  const auto a = ComputeAngles(Det(ObjectClass::kVehicle, 10, 0), {0, 0}, o);
  const double h = RadToDeg(a.half_width_rad);
  EXPECT_EQ(ClassifyGaze(a, 0.0, o), GazeZone::kFocus);
  EXPECT_EQ(ClassifyGaze(a, DegToRad(h + 4.9), o), GazeZone::kFocus);
  EXPECT_EQ(ClassifyGaze(a, DegToRad(h + 5.1), o), GazeZone::kPeripheral);
  EXPECT_EQ(ClassifyGaze(a, DegToRad(-(h + 9.9)), o), GazeZone::kPeripheral);
  EXPECT_EQ(ClassifyGaze(a, DegToRad(h + 10.1), o), GazeZone::kNotObserved);
  EXPECT_NEAR(RadToDeg(OffAxisRad(a, DegToRad(20.0))), 20.0 - h, 1e-9);
  EXPECT_EQ(OffAxisRad(a, DegToRad(3.0)), 0.0);  // inside the object's extent
}

TEST(GazeTest, OffAxisWrapsAround) {
  ObjectAngles a;
  a.bearing_rad = DegToRad(-178.0);
  a.half_width_rad = 0.0;
  EXPECT_NEAR(RadToDeg(OffAxisRad(a, DegToRad(179.0))), 3.0, 1e-9);
  EXPECT_EQ(ClassifyGaze(a, DegToRad(179.0), GazeOptions{}), GazeZone::kFocus);
}

TEST(GazeTest, OptionsValidate) {
  GazeOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.pv_outer_deg = 3.0;
  EXPECT_NE(o.Validate().find("pv_outer_deg"), std::string::npos);
}

}  // namespace
}  // namespace heed::attention
