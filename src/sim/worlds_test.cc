#include "heed/sim/worlds.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "heed/attention/analysis.h"
#include "heed/io/drive_folder.h"
#include "heed/pipeline/analyze_folder.h"
#include "src/testing/test_util.h"

namespace heed::sim {
namespace {

namespace fs = std::filesystem;
using heed::testing::ReadFile;
using heed::testing::ScratchDir;

// A small world (2 drivers x 3 laps) to keep the tests quick.
WorldParams Small(const std::string& family, uint64_t seed) {
  auto w = DrawWorld(family, seed);
  EXPECT_TRUE(w.ok()) << w.status().message();
  w->drivers = 2;
  w->laps_per_driver = 3;
  w->low_share = 0.5;
  return *w;
}

TEST(WorldsTest, FamiliesDrawDifferentWorldsDeterministically) {
  std::set<std::string> sites;
  for (const std::string& f : WorldFamilies()) {
    auto a = DrawWorld(f, 3), b = DrawWorld(f, 3), c = DrawWorld(f, 4);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok()) << f;
    EXPECT_EQ(a->head_gain, b->head_gain) << f;
    EXPECT_NE(a->head_gain, c->head_gain) << f;
    EXPECT_GE(a->head_gain, 0.6) << f;
    EXPECT_LE(a->head_gain, 1.0) << f;
    EXPECT_GE(a->head_lag_s, 0.0) << f;
    EXPECT_LE(a->head_lag_s, 0.3) << f;
    EXPECT_FALSE(a->low_modes.empty()) << f;
    sites.insert(SiteKindName(a->site));
  }
  EXPECT_GE(sites.size(), 4u);  // the four site-specific families cover every kind of site
  auto bad = DrawWorld("nowhere", 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("unknown world family 'nowhere'"), std::string::npos);
}

TEST(WorldsTest, StudyIsDeterministicAndHasTheDrawnTruth) {
  ScratchDir dir;
  const WorldParams w = Small("crossroads", 2);
  auto a = WriteWorldStudy(dir.Sub("a"), w, 2);
  auto b = WriteWorldStudy(dir.Sub("b"), w, 2);
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a->laps, 6u);
  EXPECT_EQ(ReadFile(dir.Sub("a/drive_A/head.csv")), ReadFile(dir.Sub("b/drive_A/head.csv")));
  EXPECT_EQ(ReadFile(dir.Sub("a/drive_B/objects.csv")), ReadFile(dir.Sub("b/drive_B/objects.csv")));
  const std::string truth = ReadFile(dir.Sub("a/truth.csv"));
  EXPECT_EQ(truth.rfind("driver,lap,attention,scenario,behaviour\n", 0), 0u);
  size_t low = 0, pos = 0;
  while ((pos = truth.find(",low,", pos)) != std::string::npos) ++low, ++pos;
  EXPECT_EQ(low, 3u);
  EXPECT_NE(ReadFile(dir.Sub("a/world.txt")).find("site: crossroads"), std::string::npos);
  // Every drive folder reads back.
  for (const auto& d : a->drive_dirs) {
    auto drive = io::ReadDriveFolder(d);
    ASSERT_TRUE(drive.ok()) << drive.status().message();
    EXPECT_EQ(drive->meta.laps.size(), 3u);
    EXPECT_GT(drive->objects.size(), 100u);
  }
}

// The arterial family: two lanes each way, so vehicles overtake the ego in the lane beside it
// (a track pulling ahead about one lane to the side), which no single-lane site has.
TEST(WorldsTest, ArterialHasVehiclesOvertakingInTheLaneBeside) {
  ScratchDir dir;
  WorldParams w = Small("arterial", 1);
  EXPECT_EQ(w.site, SiteKind::kArterial);
  w.traffic_headway_s = 3.0;
  auto s = WriteWorldStudy(dir.Sub("w"), w, 1);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_NE(ReadFile(dir.Sub("w/world.txt")).find("site: arterial"), std::string::npos);
  auto drive = io::ReadDriveFolder(s->drive_dirs[0]);
  ASSERT_TRUE(drive.ok()) << drive.status().message();
  std::map<int64_t, std::vector<const Detection*>> tracks;
  for (const Detection& d : drive->objects) {
    if (d.cls == ObjectClass::kVehicle) tracks[d.id].push_back(&d);
  }
  int overtakers = 0;
  for (const auto& [id, dets] : tracks) {
    if (dets.size() < 10) continue;
    double mean_y = 0;
    for (const Detection* d : dets) mean_y += std::abs(d->y_m) / static_cast<double>(dets.size());
    if (dets.back()->x_m - dets.front()->x_m > 10 && mean_y > 2.5 && mean_y < 4.8) ++overtakers;
  }
  EXPECT_GE(overtakers, 1);
}

// The decision never reads the truth: the same labels with truth.csv scrambled or removed.
TEST(WorldsTest, HeedLabelsDoNotDependOnTheTruth) {
  ScratchDir dir;
  const WorldParams w = Small("junction", 5);
  auto s = WriteWorldStudy(dir.Sub("w"), w, 5);
  ASSERT_TRUE(s.ok()) << s.status().message();
  auto label = [&]() {
    attention::AnalysisOptions o;
    o.method = attention::Method::kHeed;
    auto sites = io::ReadSitesGeoJson(s->sites_path);
    EXPECT_TRUE(sites.ok());
    std::vector<attention::CaseResult> cases;
    for (const auto& d : s->drive_dirs) {
      auto a = pipeline::AnalyzeDriveFolder(d, *sites, o);
      EXPECT_TRUE(a.ok()) << a.status().message();
      for (auto& c : a->cases) cases.push_back(std::move(c));
    }
    auto cls = attention::ClassifyCases(cases, o, nullptr);
    EXPECT_TRUE(cls.ok()) << cls.status().message();
    std::string out;
    for (size_t i = 0; i < cases.size(); ++i) {
      out += cases[i].c.id + "=" + cls->labels[i].attention + ":" +
             std::to_string(cases[i].evidence->attention_score) + "\n";
    }
    return out;
  };
  const std::string before = label();
  EXPECT_EQ(std::count(before.begin(), before.end(), '\n'), 6);
  {
    std::ofstream t(s->truth_path);  // every lap claimed low, and wrong behaviours
    t << "driver,lap,attention,scenario,behaviour\n";
    for (const char* d : {"A", "B"}) {
      for (int l = 1; l <= 3; ++l) t << d << "," << l << ",low,II,phone\n";
    }
  }
  EXPECT_EQ(label(), before);
  fs::remove(s->truth_path);
  fs::remove(dir.Sub("w/world.txt"));
  EXPECT_EQ(label(), before);
}

// The fast family: low laps shift gaze as often as regular ones (to nothing), regular drivers
// glance at mirrors and instruments; the head's gain and lag drawn are what --method heed
// recovers from the drive, without labels (the gain; the lag is not recovered within 0.05 s on
// these drives yet, see docs/evaluation.md).
TEST(WorldsTest, FastFamilyHeadGainRecoveredFromTheDrive) {
  ScratchDir dir;
  WorldParams w = Small("fast", 2);
  w.laps_per_driver = 4;
  w.head_gain = 0.7;
  w.head_lag_s = 0.2;
  w.head_hz = 40;
  w.low_modes = {{LowMode::kShifting, 1}};
  auto s = WriteWorldStudy(dir.Sub("w"), w, 2);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_NE(ReadFile(s->truth_path).find(",shifting\n"), std::string::npos);
  EXPECT_NE(ReadFile(dir.Sub("w/world.txt")).find("head_lag_s: 0.200"), std::string::npos);
  attention::AnalysisOptions o;
  o.method = attention::Method::kHeed;
  auto sites = io::ReadSitesGeoJson(s->sites_path);
  ASSERT_TRUE(sites.ok());
  for (const auto& d : s->drive_dirs) {
    auto a = pipeline::AnalyzeDriveFolder(d, *sites, o);
    ASSERT_TRUE(a.ok()) << a.status().message();
    ASSERT_FALSE(a->cases.empty());
    const auto& cal = a->cases[0].evidence->calibration;
    EXPECT_NEAR(cal.gain, 0.7, 0.05) << d;
    EXPECT_GE(cal.lag_s, 0.0) << d;
    EXPECT_LE(cal.lag_s, 0.3) << d;
  }
}

}  // namespace
}  // namespace heed::sim
