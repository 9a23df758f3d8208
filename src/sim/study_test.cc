#include "heed/sim/study.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>

#include "heed/io/drive_folder.h"
#include "src/testing/test_util.h"

namespace heed::sim {
namespace {

using heed::testing::ReadFile;
using heed::testing::ScratchDir;

TEST(StudyPlanTest, PaperTableTwo) {
  const auto plan = PaperStudyPlan(1);
  ASSERT_EQ(plan.size(), 7u);
  size_t laps = 0, low = 0, scenario_ii = 0;
  for (const auto& d : plan) {
    for (const auto& l : d.laps) {
      ++laps;
      low += l.regular ? 0 : 1;
      scenario_ii += l.scenario_ii ? 1 : 0;
    }
    EXPECT_TRUE(d.laps[0].regular) << d.driver;  // every driver starts regular
  }
  EXPECT_EQ(laps, 25u);
  EXPECT_EQ(low, 10u);
  EXPECT_EQ(scenario_ii, 10u);
  EXPECT_EQ(plan[6].driver, "G");
  EXPECT_EQ(plan[6].laps.size(), 7u);
  EXPECT_FALSE(plan[0].laps[1].regular);  // A: regular, low, low
  EXPECT_FALSE(plan[0].laps[2].regular);
  EXPECT_TRUE(plan[4].laps[2].regular);   // E: all regular
}

TEST(StudyTest, WritesReadableDeterministicDrives) {
  ScratchDir a, b, c;
  StudyOptions o;
  o.seed = 7;
  o.drivers = {PaperStudyPlan(7)[0]};  // driver A only, to keep the test short
  auto sa = WriteStudy(a.path(), o);
  ASSERT_TRUE(sa) << sa.status().message();
  auto sb = WriteStudy(b.path(), o);
  ASSERT_TRUE(sb);
  o.seed = 8;
  ASSERT_TRUE(WriteStudy(c.path(), o));
  EXPECT_EQ(sa->laps, 3u);
  for (const char* f : {"drive_A/head.csv", "drive_A/objects.csv", "drive_A/ego.csv",
                        "drive_A/drive.yaml", "truth.csv", "sites.geojson"}) {
    EXPECT_EQ(ReadFile(a.Sub(f)), ReadFile(b.Sub(f))) << f;  // same seed, same bytes
  }
  EXPECT_NE(ReadFile(a.Sub("drive_A/head.csv")), ReadFile(c.Sub("drive_A/head.csv")));
  auto drive = io::ReadDriveFolder(a.Sub("drive_A"));
  ASSERT_TRUE(drive) << drive.status().message();
  EXPECT_EQ(drive->meta.driver, "A");
  ASSERT_EQ(drive->meta.laps.size(), 3u);
  EXPECT_EQ(drive->head.size(), sa->head_rows);
  EXPECT_EQ(drive->objects.size(), sa->object_rows);
  // Head at ~30 Hz, perception at 10 Hz, both over the laps' duration.
  const double duration = drive->meta.laps.back().end - drive->meta.laps.front().start;
  EXPECT_NEAR(duration, sa->driven_s, 1e-3);
  EXPECT_GT(static_cast<double>(drive->head.size()), 25.0 * duration);
  EXPECT_LE(static_cast<double>(drive->head.size()), 30.0 * duration + 1);
  EXPECT_GT(drive->unknown_class_rows, 0u);  // unknown classes are exercised
  size_t no_face = 0, low_conf = 0;
  for (const auto& h : drive->head) {
    no_face += std::isnan(h.yaw_deg) ? 1 : 0;
    low_conf += (!std::isnan(h.yaw_deg) && h.confidence < 0.5) ? 1 : 0;
  }
  EXPECT_GT(no_face, 0u);   // dropouts beyond 60 deg
  EXPECT_GT(low_conf, 0u);  // low-confidence rows
  auto sites = io::ReadSitesGeoJson(sa->sites_path);
  ASSERT_TRUE(sites);
  EXPECT_EQ((*sites)[0].name, "junction");
  const std::string truth = ReadFile(sa->truth_path);
  EXPECT_EQ(truth.rfind("driver,lap,attention,scenario,behaviour\nA,1,regular,", 0), 0u) << truth;
}

TEST(StudyPlanTest, HardBehaviours) {
  const auto plan = PaperStudyPlan(4, true);
  std::map<Behaviour, int> count;
  for (const auto& d : plan) {
    for (const auto& l : d.laps) {
      ++count[l.behaviour];
      EXPECT_EQ(l.regular, l.behaviour == Behaviour::kAttentive);
    }
  }
  EXPECT_EQ(count[Behaviour::kAttentive], 15);
  for (Behaviour b : {Behaviour::kLookAway, Behaviour::kDaydream, Behaviour::kPhone,
                      Behaviour::kOneSide}) {
    EXPECT_GE(count[b], 2) << BehaviourName(b);  // 10 low laps spread over the four kinds
  }
  for (const auto& d : PaperStudyPlan(4, false)) {
    for (const auto& l : d.laps) {
      EXPECT_TRUE(l.regular || l.behaviour == Behaviour::kLookAway);
    }
  }
}

TEST(StudyTest, PhoneGlancesPitchDown) {
  ScratchDir dir;
  StudyOptions o;
  o.drivers = {DriverPlan{"P", {LapPlan{1, false, false, Behaviour::kPhone}}}};
  auto s = WriteStudy(dir.path(), o);
  ASSERT_TRUE(s) << s.status().message();
  auto d = io::ReadDriveFolder(dir.Sub("drive_P"));
  ASSERT_TRUE(d);
  size_t valid = 0;
  std::vector<double> down_yaw;
  for (const auto& h : d->head) {
    if (std::isnan(h.pitch_deg)) continue;
    ++valid;
    if (h.pitch_deg < -25.0) down_yaw.push_back(std::abs(h.yaw_deg));
  }
  EXPECT_GT(down_yaw.size(), valid / 10);
  // Yaw near 0 while looking down (outliers and saccades aside).
  std::nth_element(down_yaw.begin(), down_yaw.begin() + down_yaw.size() / 2, down_yaw.end());
  EXPECT_LT(down_yaw[down_yaw.size() / 2], 8.0);
}

TEST(StudyTest, LongDrivePlanCoversTheDuration) {
  const auto plan = LongDrivePlan(1.0, 3);
  ASSERT_EQ(plan.size(), 1u);
  EXPECT_GE(plan[0].laps.size(), 36u);
}

TEST(StudyTest, MaxDriveDurationEndsTheDrive) {
  ScratchDir dir;
  StudyOptions o;
  o.drivers = LongDrivePlan(0.2, 3);
  o.max_drive_s = 0.2 * 3600.0;
  auto s = WriteStudy(dir.path(), o);
  ASSERT_TRUE(s) << s.status().message();
  EXPECT_GE(s->driven_s, 720.0);
  EXPECT_LT(s->driven_s, 720.0 + 200.0);  // ends with the lap that reaches 12 minutes
  EXPECT_LT(s->laps, o.drivers[0].laps.size());
}

// The head-pose measurement shared by the default study and the worlds.
TEST(HeadMeterTest, NoiseDropoutsPitchAndGaps) {
  HeadMeterOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.gap_rate_per_s = 0.0;
  o.outlier_rate = 0.0;
  o.low_confidence_rate = 0.0;
  o.noise_deg = 1.0;
  HeadMeter meter(o);
  std::mt19937_64 rng(7);
  double sum = 0, sq = 0;
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    const auto h = meter.Measure(i / 30.0, 10.0, -5.0, 1.0 / 30, rng);
    ASSERT_TRUE(h.has_value());
    sum += h->yaw_deg;
    sq += (h->yaw_deg - 10.0) * (h->yaw_deg - 10.0);
    EXPECT_GE(h->confidence, 0.7);
    EXPECT_FALSE(std::isnan(h->pitch_deg));
  }
  EXPECT_NEAR(sum / n, 10.0, 0.1);
  EXPECT_NEAR(std::sqrt(sq / n), 1.0, 0.1);
  // Beyond the dropout yaw no face is found: an empty yaw with confidence 0.
  const auto away = meter.Measure(200.0, 75.0, -5.0, 1.0 / 30, rng);
  ASSERT_TRUE(away.has_value());
  EXPECT_TRUE(std::isnan(away->yaw_deg));
  EXPECT_EQ(away->confidence, 0.0);
  // Without pitch the rows carry none; with gaps some samples give no row at all.
  o.has_pitch = false;
  o.gap_rate_per_s = 2.0;
  HeadMeter gappy(o);
  int rows = 0;
  for (int i = 0; i < n; ++i) {
    const auto h = gappy.Measure(i / 30.0, 0.0, -5.0, 1.0 / 30, rng);
    if (!h) continue;
    ++rows;
    EXPECT_TRUE(std::isnan(h->pitch_deg));
  }
  EXPECT_GT(rows, n / 10);
  EXPECT_LT(rows, n * 9 / 10);
}

TEST(HeadMeterTest, Validate_badarg) {
  HeadMeterOptions o;
  o.gap_max_s = o.gap_min_s;
  EXPECT_NE(o.Validate(), "");
  o = {};
  o.noise_deg = 0.0;
  EXPECT_NE(o.Validate(), "");
  o = {};
  o.outlier_rate = 1.5;
  EXPECT_NE(o.Validate(), "");
}

}  // namespace
}  // namespace heed::sim
