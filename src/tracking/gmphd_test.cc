#include "heed/tracking/gmphd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "heed/tracking/metrics.h"
#include "heed/tracking/vo_ma.h"

namespace heed::tracking {
namespace {

Gaussian G(double w, Vec4 m, Mat4 P = Mat4::Identity(), uint64_t label = 1) {
  Gaussian g;
  g.w = w;
  g.m = m;
  g.P = P;
  g.label = label;
  return g;
}

TEST(GmPhdTest, PredictConstantVelocity) {
  const ConstantVelocity cv(0.0);
  uint64_t next = 10;
  const Mixture p = Predict({G(0.8, Vec4(0, 0, 1, 2))}, cv, 2.0, 0.9, SpawnModel{}, &next);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NEAR(p[0].w, 0.72, 1e-12);
  EXPECT_TRUE(p[0].m.isApprox(Vec4(2, 4, 1, 2)));
  Mat4 F = Mat4::Identity();
  F(0, 2) = F(1, 3) = 2.0;
  EXPECT_TRUE(p[0].P.isApprox(F * F.transpose()));
  EXPECT_EQ(p[0].label, 1u);  // labels survive prediction
  // Q of the white-noise acceleration model.
  const ConstantVelocity q5(5.0);
  EXPECT_NEAR(q5.Q(1.0)(0, 0), 25.0 / 4, 1e-12);
  EXPECT_NEAR(q5.Q(1.0)(0, 2), 25.0 / 2, 1e-12);
  EXPECT_NEAR(q5.Q(1.0)(3, 3), 25.0, 1e-12);
  // Spawning adds a component with a new label.
  SpawnModel sp;
  sp.weight = 0.05;
  const Mixture s = Predict({G(1.0, Vec4(0, 0, 1, 0))}, cv, 1.0, 1.0, sp, &next);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(s[1].w, 0.05, 1e-12);
  EXPECT_EQ(s[1].label, 10u);
}

TEST(GmPhdTest, UpdateKnownAnswer) {
  UpdaterOptions o;
  o.p_detect = 0.9;
  o.R = Mat2::Identity();
  o.clutter_intensity = 0.01;
  const Mixture u = Update({G(1.0, Vec4(0, 0, 0, 0))}, {Vec2(0, 0)}, o);
  ASSERT_EQ(u.size(), 2u);
  EXPECT_NEAR(u[0].w, 0.1, 1e-12);  // missed detection
  // S = P_pos + R = 2 I: N(0; 0, S) = 1 / (2 pi * 2).
  const double q = 1.0 / (2 * std::numbers::pi * 2.0);
  EXPECT_NEAR(u[1].w, 0.9 * q / (0.01 + 0.9 * q), 1e-12);
  // Kalman gain 1/2 on position: P_pos halves, velocity unchanged.
  EXPECT_NEAR(u[1].P(0, 0), 0.5, 1e-12);
  EXPECT_NEAR(u[1].P(2, 2), 1.0, 1e-12);
  const Mixture v = Update({G(1.0, Vec4(0, 0, 0, 0))}, {Vec2(2, 0)}, o);
  EXPECT_NEAR(v[1].m(0), 1.0, 1e-12);  // half-way to the measurement
  // Gating drops far measurements.
  o.gate_sigma = 3.0;
  EXPECT_EQ(Update({G(1.0, Vec4::Zero())}, {Vec2(100, 0)}, o).size(), 1u);
}

TEST(GmPhdTest, ReducePruneMergeCap) {
  ReducerOptions o;
  o.prune_threshold = 1e-3;
  o.merge_threshold = 4.0;
  o.max_components = 2;
  const Mixture r = Reduce({G(0.6, Vec4(0, 0, 0, 0), Mat4::Identity(), 1),
                            G(0.2, Vec4(1, 0, 0, 0), Mat4::Identity(), 2),
                            G(1e-4, Vec4(50, 0, 0, 0), Mat4::Identity(), 3),
                            G(0.3, Vec4(100, 0, 0, 0), Mat4::Identity(), 4),
                            G(0.1, Vec4(200, 0, 0, 0), Mat4::Identity(), 5)},
                           o);
  ASSERT_EQ(r.size(), 2u);  // pruned one, merged two, capped at two
  EXPECT_NEAR(r[0].w, 0.8, 1e-12);
  EXPECT_NEAR(r[0].m(0), 0.25, 1e-12);  // weighted mean
  EXPECT_EQ(r[0].label, 1u);            // the heavier component's label
  // Covariance of the merge: mean of P plus the spread of the means.
  EXPECT_NEAR(r[0].P(0, 0), 1.0 + (0.6 * 0.0625 + 0.2 * 0.5625) / 0.8, 1e-12);
  EXPECT_EQ(r[1].label, 4u);
}

TEST(GmPhdTest, ExtractRoundsAndRelabelsDuplicates) {
  uint64_t next = 100;
  Mixture m = {G(1.6, Vec4(0, 0, 0, 0), Mat4::Identity(), 1), G(0.7, Vec4(9, 0, 0, 0), Mat4::Identity(), 1),
               G(0.3, Vec4(5, 0, 0, 0), Mat4::Identity(), 2)};
  const auto s = Extract(&m, ExtractorOptions{}, &next);
  ASSERT_EQ(s.size(), 3u);  // round(1.6) = 2 and 1; the 0.3 one is below the threshold
  EXPECT_EQ(s[0].label, 1u);
  EXPECT_NE(s[1].label, 1u);
  EXPECT_NE(s[2].label, 1u);
  EXPECT_NE(m[1].label, 1u);  // the lighter duplicate keeps its new label in the mixture
}

// Two targets cross paths (an X, passing 2.1 m apart at the closest); labels stay with them.
TEST(GmPhdTest, LabelsContinueThroughACrossing) {
  GmPhdOptions o;
  o.update.p_detect = 0.95;
  o.update.R = Mat2::Identity() * 0.25;
  o.update.clutter_intensity = 1e-4;
  o.reduce.merge_threshold = 4.0;
  auto motion = std::make_shared<ConstantVelocity>(0.5);
  auto birth = std::make_shared<AdaptiveBirth>(0.05, 1.0, 5.0);
  GmPhdFilter f(o, motion, birth);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0, 0.5);
  std::uniform_real_distribution<double> u(0, 1);
  IdSwitchCounter sw(1.0);
  uint64_t label_a_start = 0, label_a_end = 0;
  for (int k = 0; k <= 40; ++k) {
    const double t = k * 0.5;
    const Vec2 a(-50 + 5 * t, -50 + 5 * t), b(-38 + 4 * t, 50 - 5 * t);  // closest at t = 10
    std::vector<Vec2> z;
    for (const Vec2& x : {a, b}) {
      if (u(rng) < o.update.p_detect) z.emplace_back(x.x() + n(rng), x.y() + n(rng));
    }
    const auto st = f.Step(z, 0.5);
    std::vector<uint64_t> labels;
    std::vector<Eigen::Vector2d> est;
    for (const auto& s : st.states) {
      labels.push_back(s.label);
      est.emplace_back(s.m(0), s.m(1));
    }
    if (k >= 4) sw.Add({1, 2}, {a, b}, labels, est);
    auto nearest = [&](const Vec2& x) {
      uint64_t best = 0;
      double d = 1e300;
      for (const auto& s : st.states) {
        if ((s.m.head<2>() - x).norm() < d) {
          d = (s.m.head<2>() - x).norm();
          best = s.label;
        }
      }
      return best;
    };
    if (k == 6) label_a_start = nearest(a);
    if (k == 40) label_a_end = nearest(a);
  }
  EXPECT_NE(label_a_start, 0u);
  EXPECT_EQ(label_a_start, label_a_end);
  EXPECT_EQ(sw.switches(), 0u);
}

TEST(GmPhdTest, VoMaCardinalityFollowsTheTruth) {
  VoMaOptions o;
  o.runs = 10;
  const VoMaSummary s = RunVoMa(o);
  ASSERT_EQ(s.truth_cardinality.size(), 100u);
  EXPECT_EQ(s.truth_cardinality[30], 2);
  EXPECT_EQ(s.truth_cardinality[80], 3);
  EXPECT_NEAR(s.mean_cardinality[30], 2.0, 0.3);
  EXPECT_NEAR(s.mean_cardinality[85], 3.0, 0.4);  // the spawn at k = 66 is picked up
  EXPECT_LT(s.mean_ospa_m, 20.0);
  EXPECT_LT(s.mean_abs_cardinality_error, 0.5);
}

TEST(GmPhdTest, OptionsValidate) {
  GmPhdOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.update.p_detect = 1.0;
  EXPECT_NE(o.Validate().find("p_detect"), std::string::npos);
}

}  // namespace
}  // namespace heed::tracking
