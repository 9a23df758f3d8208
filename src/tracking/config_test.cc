#include "heed/tracking/config.h"

#include <gtest/gtest.h>

#include "src/testing/test_util.h"

namespace heed::tracking {
namespace {

TEST(TrackerConfig, LoadsClassParametersOverDefaults) {
  testing::ScratchDir dir;
  const std::string p = dir.Write("c.yaml",
                                  "pedestrian:\n  sigma_a_mps2: 0.5\n  p_detect: 0.7\n"
                                  "vehicle: {meas_sd_m: 0.5, max_components: 50}\n");
  auto c = LoadTrackerConfig(p);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_DOUBLE_EQ(c->classes[1].sigma_a_mps2, 0.5);
  EXPECT_DOUBLE_EQ(c->classes[1].p_detect, 0.7);
  EXPECT_DOUBLE_EQ(c->classes[1].birth_vel_sd_mps, 1.5);  // default kept
  EXPECT_DOUBLE_EQ(c->classes[0].meas_sd_m, 0.5);
  EXPECT_EQ(c->classes[0].max_components, 50);
  const GmPhdOptions o = c->classes[0].ToFilterOptions();
  EXPECT_DOUBLE_EQ(o.update.R(0, 0), 0.25);
  EXPECT_EQ(o.reduce.max_components, 50u);
  EXPECT_TRUE(LoadTrackerConfig(dir.Write("empty.yaml", "")).ok());
}

TEST(TrackerConfig, badarg) {
  testing::ScratchDir dir;
  auto expect = [&](const std::string& text, const std::string& needle) {
    auto c = LoadTrackerConfig(dir.Write("b.yaml", text));
    ASSERT_FALSE(c.ok()) << text;
    EXPECT_NE(c.status().message().find(needle), std::string::npos) << c.status().message();
    EXPECT_NE(c.status().message().find("b.yaml"), std::string::npos);
  };
  expect("truck: {sigma_a_mps2: 1}\n", "unknown class");
  expect("vehicle: {sigma: 1}\n", "'vehicle.sigma': unknown key");
  expect("vehicle: {p_detect: abc}\n", "expected a number");
  expect("vehicle: {p_detect: 1.5}\n", "p_detect");
  expect("vehicle: {meas_sd_m: -1}\n", "must be > 0");
  expect("vehicle: [1, 2\n", "malformed YAML");
  expect("- 1\n- 2\n", "expected a map");
  EXPECT_FALSE(LoadTrackerConfig(dir.Sub("none.yaml")).ok());
}

}  // namespace
}  // namespace heed::tracking
