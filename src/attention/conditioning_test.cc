#include "heed/attention/conditioning.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

std::vector<HeadSample> Series(double dt, const std::vector<double>& yaw) {
  std::vector<HeadSample> h;
  for (size_t i = 0; i < yaw.size(); ++i) {
    HeadSample s;
    s.t = 1000.0 + static_cast<double>(i) * dt;
    s.yaw_deg = yaw[i];
    h.push_back(s);
  }
  return h;
}

TEST(ConditioningTest, DropsInvalidAndLowConfidence) {
  auto h = Series(0.04, {1, 2, 3, 4});
  h[1].yaw_deg = kNaN;
  h[2].confidence = 0.49;
  h[3].confidence = 0.5;  // kept: the threshold is inclusive
  HeadConditioningOptions o;
  o.smoothing_half_window_s = 0.0;
  const auto c = ConditionHeadYaw(h, o);
  EXPECT_EQ(c.n_invalid, 2u);
  ASSERT_EQ(c.t.size(), 2u);
  EXPECT_NEAR(RadToDeg(c.yaw_rad[1]), 4.0, 1e-12);
}

TEST(ConditioningTest, HampelRemovesASpikeButNotAStep) {
  std::vector<double> y(60, 10.0);
  for (size_t i = 30; i < 60; ++i) y[i] = 30.0;  // a real head turn
  y[10] = 40.0;                                  // a spike
  HeadConditioningOptions o;
  const auto c = ConditionHeadYaw(Series(1.0 / 30.0, y), o);
  EXPECT_EQ(c.n_outliers, 1u);
  EXPECT_EQ(c.t.size(), 59u);
}

TEST(ConditioningTest, HampelThresholdFloorIsTwoDegrees) {
  // Constant signal: MAD = 0, so the threshold is the 2 deg floor.
  std::vector<double> y(31, 0.0);
  y[15] = 1.9;
  y[5] = 2.1;
  const auto c = ConditionHeadYaw(Series(1.0 / 30.0, y), HeadConditioningOptions{});
  EXPECT_EQ(c.n_outliers, 1u);  // only the 2.1 deg sample
}

TEST(ConditioningTest, HampelNeedsThreeNeighbours) {
  // Two samples 0.3 s apart and a far one: windows hold fewer than 3 samples, nothing removed.
  std::vector<HeadSample> h = Series(0.3, {0.0, 50.0});
  HeadSample far;
  far.t = 1010.0;
  far.yaw_deg = -80.0;
  h.push_back(far);
  const auto c = ConditionHeadYaw(h, HeadConditioningOptions{});
  EXPECT_EQ(c.n_outliers, 0u);
  EXPECT_EQ(c.t.size(), 3u);
}

TEST(ConditioningTest, CentredMovingAverage) {
  // 0.04 s spacing: the +-0.1 s window holds two neighbours each side.
  const auto c = ConditionHeadYaw(Series(0.04, {0, 4, 8, 12, 16, 20, 24}), HeadConditioningOptions{});
  ASSERT_EQ(c.t.size(), 7u);
  EXPECT_NEAR(RadToDeg(c.yaw_rad[0]), (0 + 4 + 8) / 3.0, 1e-9);       // edge: 3 samples
  EXPECT_NEAR(RadToDeg(c.yaw_rad[1]), (0 + 4 + 8 + 12) / 4.0, 1e-9);  // 4 samples
  EXPECT_NEAR(RadToDeg(c.yaw_rad[3]), 12.0, 1e-9);                    // interior of a ramp
}

TEST(ConditioningTest, InterpolationAndGaps) {
  std::vector<HeadSample> h = Series(0.1, {0, 10});  // t = 1000.0, 1000.1
  HeadSample late;
  late.t = 1000.7;  // 0.6 s after the previous sample: a gap
  late.yaw_deg = 20;
  h.push_back(late);
  HeadConditioningOptions o;
  o.smoothing_half_window_s = 0.0;
  const auto c = ConditionHeadYaw(h, o);
  EXPECT_NEAR(RadToDeg(*c.YawAt(1000.05)), 5.0, 1e-9);
  EXPECT_NEAR(RadToDeg(*c.YawAt(1000.1)), 10.0, 1e-9);
  EXPECT_FALSE(c.YawAt(1000.4));  // inside the gap: no head data
  EXPECT_NEAR(RadToDeg(*c.YawAt(1000.7)), 20.0, 1e-9);
  EXPECT_FALSE(c.YawAt(999.9));
  EXPECT_FALSE(c.YawAt(1000.8));
  HeadSampler s(c);
  EXPECT_NEAR(RadToDeg(*s.YawAt(1000.05)), 5.0, 1e-9);
  EXPECT_FALSE(s.YawAt(1000.4));
  EXPECT_NEAR(RadToDeg(*s.YawAt(1000.7)), 20.0, 1e-9);
}

TEST(ConditioningTest, OptionsValidate) {
  HeadConditioningOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.min_confidence = 2;
  EXPECT_NE(o.Validate().find("min_confidence"), std::string::npos);
}

}  // namespace
}  // namespace heed::attention

namespace heed::attention {
namespace {

double BruteMedian(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The sliding sorted-window Hampel filter must decide exactly as the textbook definition does.
TEST(ConditioningTest, HampelMatchesBruteForceDefinition) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<HeadSample> h;
    double t = 0.0;
    for (int i = 0; i < 600; ++i) {
      t += u(rng) < 0.02 ? 0.7 : (u(rng) < 0.5 ? 1.0 / 30.0 : 0.05);  // gaps and jitter
      HeadSample s;
      s.t = t;
      s.yaw_deg = 15.0 * std::sin(t) + noise(rng) + (u(rng) < 0.05 ? 30.0 : 0.0);
      if (u(rng) < 0.1) s.yaw_deg = std::round(s.yaw_deg);  // ties in the window
      h.push_back(s);
    }
    HeadConditioningOptions o;
    o.smoothing_half_window_s = 0.0;
    const auto c = ConditionHeadYaw(h, o);
    std::vector<double> kept;
    for (size_t i = 0; i < h.size(); ++i) {
      std::vector<double> w;
      for (const auto& s : h) {
        if (std::abs(s.t - h[i].t) <= 0.5) w.push_back(s.yaw_deg);
      }
      bool outlier = false;
      if (w.size() >= 3) {
        const double m = BruteMedian(w);
        std::vector<double> dev;
        for (double y : w) dev.push_back(std::abs(y - m));
        const double sd = 1.4826 * BruteMedian(dev);
        outlier = std::abs(h[i].yaw_deg - m) > std::max(3.0 * sd, 2.0);
      }
      if (!outlier) kept.push_back(h[i].t);
    }
    ASSERT_EQ(c.t, kept) << "trial " << trial;
  }
}

}  // namespace
}  // namespace heed::attention
