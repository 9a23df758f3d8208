#include "heed/ingest/transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace heed::ingest {
namespace {

constexpr double kPi = std::numbers::pi;

// A rotation of `yaw` rad about z, then a translation.
Transform YawAt(double yaw, double tx, double ty, double tz = 0) {
  Transform t;
  t.q = {0, 0, std::sin(yaw / 2), std::cos(yaw / 2)};
  t.tx = tx;
  t.ty = ty;
  t.tz = tz;
  return t;
}

TEST(Transform, EulerOfKnownRotations) {
  const auto yaw = ToEuler({0, 0, std::sin(kPi / 4), std::cos(kPi / 4)});
  ASSERT_TRUE(yaw);
  EXPECT_NEAR(yaw->yaw, kPi / 2, 1e-12);
  EXPECT_NEAR(yaw->pitch, 0, 1e-12);
  EXPECT_NEAR(yaw->roll, 0, 1e-12);
  // Not normalised: the same rotation.
  const auto scaled = ToEuler({0, 0, 3 * std::sin(kPi / 4), 3 * std::cos(kPi / 4)});
  ASSERT_TRUE(scaled);
  EXPECT_NEAR(scaled->yaw, kPi / 2, 1e-12);
  EXPECT_FALSE(ToEuler({0, 0, 0, 0}));
  EXPECT_FALSE(ToEuler({NAN, 0, 0, 1}));
  // Z-Y-X angles back from FromRpyDeg.
  const double rpy[3] = {10, -20, 30};
  const auto e = ToEuler(FromRpyDeg(rpy));
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->roll, 10 * kPi / 180, 1e-12);
  EXPECT_NEAR(e->pitch, -20 * kPi / 180, 1e-12);
  EXPECT_NEAR(e->yaw, 30 * kPi / 180, 1e-12);
  // q * q^-1 is the identity.
  const Quat id = Mul(FromRpyDeg(rpy), Conjugate(FromRpyDeg(rpy)));
  EXPECT_NEAR(id.w, 1, 1e-12);
  EXPECT_NEAR(std::hypot(id.x, id.y, id.z), 0, 1e-12);
}

TEST(Transform, ComposeRotatesTheChildTranslation) {
  // parent <- a: yaw 90 deg at (1, 0); a <- b: (2, 0) in a = (1, 2) in parent, yaw 180 deg.
  const Transform t = Compose(YawAt(kPi / 2, 1, 0), YawAt(kPi / 2, 2, 0));
  EXPECT_NEAR(t.tx, 1, 1e-12);
  EXPECT_NEAR(t.ty, 2, 1e-12);
  EXPECT_NEAR(std::fabs(ToEuler(t.q)->yaw), kPi, 1e-12);
  const Eigen::Matrix4d m = ToMatrix(t);
  EXPECT_NEAR(m(0, 3), 1, 1e-12);
  EXPECT_NEAR(m(0, 0), -1, 1e-12);
  EXPECT_EQ(RowMajor({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16})(1, 2), 7);
  EXPECT_EQ(StripSlash("//base_link"), "base_link");
  EXPECT_EQ(StripSlash("map"), "map");
}

TEST(TransformBuffer, ChainOnChainAndLookup) {
  TransformBuffer tf;
  EXPECT_FALSE(tf.Chain("map", "base_link"));  // nothing yet
  tf.Set("map", "odom", YawAt(kPi / 2, 10, 0));
  EXPECT_FALSE(tf.Chain("map", "base_link"));            // incomplete
  EXPECT_FALSE(tf.OnChain("map", "base_link", "odom"));  // base_link's parent unknown
  tf.Set("odom", "base_link", YawAt(0, 1, 0));
  EXPECT_TRUE(tf.OnChain("map", "base_link", "base_link"));
  EXPECT_TRUE(tf.OnChain("map", "base_link", "odom"));
  EXPECT_FALSE(tf.OnChain("map", "base_link", "map"));
  const auto c = tf.Chain("map", "base_link");
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->tx, 10, 1e-12);
  EXPECT_NEAR(c->ty, 1, 1e-12);
  EXPECT_NEAR(ToEuler(c->q)->yaw, kPi / 2, 1e-12);
  // A replaced edge counts from then on.
  tf.Set("odom", "base_link", YawAt(0, 2, 0));
  EXPECT_NEAR(tf.Chain("map", "base_link")->ty, 2, 1e-12);
  // Siblings through their common parent: lidar and camera under base_link.
  tf.Set("base_link", "lidar", YawAt(0, 0, 0, 1.5));
  tf.Set("base_link", "camera", YawAt(0, 0.5, 0, 1.0));
  const auto cam_from_lidar = tf.Lookup("camera", "lidar");
  ASSERT_TRUE(cam_from_lidar);
  const Eigen::Vector4d p = *cam_from_lidar * Eigen::Vector4d(0, 0, 0, 1);
  EXPECT_NEAR(p.x(), -0.5, 1e-12);
  EXPECT_NEAR(p.z(), 0.5, 1e-12);
  EXPECT_FALSE(tf.Lookup("camera", "elsewhere"));
  // A cycle ends: no chain, no hang.
  tf.Set("b", "a", Transform{});
  tf.Set("a", "b", Transform{});
  EXPECT_FALSE(tf.Chain("map", "a"));
  EXPECT_FALSE(tf.OnChain("map", "a", "c"));
}

}  // namespace
}  // namespace heed::ingest
