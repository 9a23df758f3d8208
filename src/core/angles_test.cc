#include "heed/core/angles.h"

#include <gtest/gtest.h>

namespace heed {
namespace {

TEST(AnglesTest, WrapDegMapsToHalfOpenRange) {
  EXPECT_DOUBLE_EQ(WrapDeg(0.0), 0.0);
  EXPECT_DOUBLE_EQ(WrapDeg(180.0), -180.0);  // [-180, 180): +180 maps to -180
  EXPECT_DOUBLE_EQ(WrapDeg(-180.0), -180.0);
  EXPECT_DOUBLE_EQ(WrapDeg(190.0), -170.0);
  EXPECT_DOUBLE_EQ(WrapDeg(-190.0), 170.0);
  EXPECT_DOUBLE_EQ(WrapDeg(540.0), -180.0);
  EXPECT_DOUBLE_EQ(WrapDeg(-725.0), -5.0);
  EXPECT_DOUBLE_EQ(WrapDeg(359.0), -1.0);
}

TEST(AnglesTest, WrapRadMatchesWrapDeg) {
  for (double deg = -1000.0; deg <= 1000.0; deg += 7.3) {
    EXPECT_NEAR(RadToDeg(WrapRad(DegToRad(deg))), WrapDeg(deg), 1e-9) << deg;
    const double w = WrapRad(DegToRad(deg));
    EXPECT_GE(w, -kPi);
    EXPECT_LT(w, kPi);
  }
}

TEST(AnglesTest, DifferenceAcrossTheWrap) {
  // 179 deg and -179 deg are 2 deg apart, not 358.
  EXPECT_NEAR(RadToDeg(AngleDiffRad(DegToRad(-179.0), DegToRad(179.0))), 2.0, 1e-9);
  EXPECT_NEAR(RadToDeg(AngleDiffRad(DegToRad(179.0), DegToRad(-179.0))), -2.0, 1e-9);
  EXPECT_NEAR(DegToRad(90.0), kPi / 2.0, 1e-15);
}

}  // namespace
}  // namespace heed
