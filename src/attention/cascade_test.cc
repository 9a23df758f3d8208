#include "heed/attention/cascade.h"

#include <gtest/gtest.h>

namespace heed::attention {
namespace {

CaseFeatures F(size_t nv, size_t np, double fvv, double pvv, double fvp, double pvp) {
  CaseFeatures f;
  f.n_vehicle = nv;
  f.n_pedestrian = np;
  f.fv_vehicle = fvv;
  f.pv_vehicle = pvv;
  f.fv_pedestrian = fvp;
  f.pv_pedestrian = pvp;
  f.vehicle_share = static_cast<double>(nv) / static_cast<double>(nv + np);
  f.head_coverage = 0.9;
  return f;
}

std::vector<CaseFeatures> Study() {
  return {
      F(100, 0, 0.45, 0.08, 0, 0),     F(120, 2, 0.40, 0.10, 0.5, 0),  // regular, Scenario I
      F(90, 60, 0.42, 0.06, 0.35, 0.1), F(80, 70, 0.38, 0.09, 0.30, 0.05),  // regular, II
      F(110, 1, 0.08, 0.06, 0, 0),     F(100, 0, 0.05, 0.07, 0, 0),    // low, I
      F(70, 60, 0.10, 0.05, 0.06, 0.04), F(95, 50, 0.07, 0.08, 0.05, 0.03),  // low, II
      F(5, 0, 0.9, 0.1, 0, 0),  // too few detections: insufficient
  };
}

TEST(CascadeTest, LabelsRegularLowAndScenarios) {
  const auto cases = Study();
  auto m = FitCascade(cases, EligibilityOptions{}, KMeansOptions{});
  ASSERT_TRUE(m) << m.status().message();
  const auto labels = ApplyCascade(*m, cases, EligibilityOptions{});
  const std::vector<std::string> attention = {"regular", "regular", "regular", "regular", "low",
                                              "low",     "low",     "low",     "insufficient"};
  const std::vector<std::string> scenario = {"I", "I", "II", "II", "I", "I", "II", "II", ""};
  for (size_t i = 0; i < cases.size(); ++i) {
    EXPECT_EQ(labels[i].attention, attention[i]) << i;
    EXPECT_EQ(labels[i].scenario, scenario[i]) << i;
  }
  // Scores: positive for regular vehicle observation, in [-1, 1], 0 without pedestrians.
  EXPECT_GT(*labels[0].s_vehicle, 0.0);
  EXPECT_LT(*labels[4].s_vehicle, 0.0);
  EXPECT_EQ(*labels[0].s_pedestrian, 0.0);
  EXPECT_FALSE(labels[8].s_vehicle.has_value());
  for (const auto& l : labels) {
    if (l.s_vehicle) {
      EXPECT_LE(std::abs(*l.s_vehicle), 1.0);
    }
  }
  EXPECT_EQ(m->vehicle.labels[static_cast<size_t>(m->vehicle.positive)], "regular");
  EXPECT_EQ(m->scenario.labels[static_cast<size_t>(m->scenario.positive)], "I");
  EXPECT_EQ(m->vehicle.sizes[0] + m->vehicle.sizes[1], 8u);
  EXPECT_EQ(m->pedestrian.sizes[0] + m->pedestrian.sizes[1], 6u);  // cases with pedestrians
}

TEST(CascadeTest, ScoreIsRelativeDistance) {
  BinaryClassifier c;
  c.centroids = {std::vector<double>{0.0, 0.0}, std::vector<double>{1.0, 0.0}};
  c.positive = 1;
  EXPECT_DOUBLE_EQ(c.Score({1.0, 0.0}), 1.0);
  EXPECT_DOUBLE_EQ(c.Score({0.0, 0.0}), -1.0);
  EXPECT_DOUBLE_EQ(c.Score({0.5, 0.0}), 0.0);
  EXPECT_DOUBLE_EQ(c.Score({0.75, 0.0}), (0.75 - 0.25) / 1.0);
  c.centroids[0] = c.centroids[1];
  EXPECT_DOUBLE_EQ(c.Score({1.0, 0.0}), 0.0);  // both distances 0
}

TEST(CascadeTest, EligibilityRules) {
  EligibilityOptions o;
  CaseFeatures f = F(6, 4, 0, 0, 0, 0);
  EXPECT_TRUE(IsEligible(f, o));  // exactly 10 detections
  f.head_coverage = 0.49;
  EXPECT_FALSE(IsEligible(f, o));
  f.head_coverage.reset();
  EXPECT_FALSE(IsEligible(f, o));
  EXPECT_FALSE(IsEligible(F(5, 4, 0, 0, 0, 0), o));
}

TEST(CascadeTest, Badarg) {
  // No case has pedestrians: the pedestrian classifier cannot split.
  std::vector<CaseFeatures> cases = {F(100, 0, 0.4, 0.1, 0, 0), F(100, 0, 0.1, 0.1, 0, 0),
                                     F(100, 0, 0.45, 0.1, 0, 0)};
  auto m = FitCascade(cases, EligibilityOptions{}, KMeansOptions{});
  ASSERT_FALSE(m);
  EXPECT_EQ(m.status().code(), ErrorCode::kCannotFit);
  EXPECT_NE(m.status().message().find("pedestrian classifier"), std::string::npos)
      << m.status().message();
  auto few = FitCascade({F(100, 3, 0.4, 0.1, 0, 0)}, EligibilityOptions{}, KMeansOptions{});
  ASSERT_FALSE(few);
  EXPECT_NE(few.status().message().find("1 eligible case(s)"), std::string::npos);
}

}  // namespace
}  // namespace heed::attention
