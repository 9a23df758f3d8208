// The live monitor's rules (docs/method.md M11) on hand-built input sequences with exact event
// times, the replay's determinism and causality, and the CLI's bad-input contract.
#include "heed/monitor/monitor.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "heed/core/angles.h"
#include "heed/io/drive_folder.h"
#include "heed/monitor/replay.h"
#include "heed/sim/study.h"
#include "src/testing/test_util.h"

namespace heed::monitor {
namespace {

using heed::testing::ReadFile;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

constexpr double kTol = 1e-9;

// Feeds a monitor and collects its events.
class Feed {
 public:
  explicit Feed(MonitorOptions o = {}, std::vector<Site> sites = {})
      : m_(o, std::move(sites), Vec2{0.0, 0.0}) {}
  void Head(double t, double yaw_deg, double pitch_deg = -5.0, double confidence = 1.0) {
    HeadSample h;
    h.t = t;
    h.yaw_deg = yaw_deg;
    h.pitch_deg = pitch_deg;
    h.confidence = confidence;
    ASSERT_TRUE(m_.OnHead(h).ok());
    Collect();
  }
  void Step(double t, std::vector<Detection> dets) {
    for (auto& d : dets) d.t = t;
    ASSERT_TRUE(m_.OnPerception(t, dets).ok());
    Collect();
  }
  void Advance(double t) {
    ASSERT_TRUE(m_.AdvanceTo(t).ok());
    Collect();
  }
  // Time of the first event of `kind` (and `level` when given), NaN when none.
  double First(Kind kind, int level = -1) const {
    for (const auto& e : events_) {
      if (e.kind == kind && (level < 0 || static_cast<int>(e.level) == level)) return e.t;
    }
    return kNaN;
  }
  size_t Count(Kind kind) const {
    return static_cast<size_t>(std::count_if(
        events_.begin(), events_.end(), [&](const MonitorEvent& e) { return e.kind == kind; }));
  }
  const std::vector<MonitorEvent>& events() const { return events_; }
  Monitor& monitor() { return m_; }
  std::string Dump() const {
    std::string s;
    for (const auto& e : events_) s += FormatEvent(e) + "\n";
    return s;
  }

 private:
  void Collect() {
    for (auto& e : m_.TakeEvents()) events_.push_back(std::move(e));
  }
  Monitor m_;
  std::vector<MonitorEvent> events_;
};

Detection Det(ObjectClass cls, double x, double y, int64_t id = -1) {
  Detection d;
  d.cls = cls;
  d.x_m = x;
  d.y_m = y;
  d.id = id;
  return d;
}

constexpr int kLow = static_cast<int>(Level::kLow);
constexpr int kHigh = static_cast<int>(Level::kHigh);

// 10 Hz samples k0..k1-1 (t = k / 10) at `yaw_deg`.
void Samples(Feed& f, int k0, int k1, double yaw_deg, double pitch_deg = -5.0) {
  for (int k = k0; k < k1; ++k) f.Head(k / 10.0, yaw_deg, pitch_deg);
}

TEST(MonitorOptions, DefaultsAreValidAndBadValuesAreNamed) {
  EXPECT_EQ(MonitorOptions{}.Validate(), "");
  MonitorOptions o;
  o.distraction_s = 0.0;
  EXPECT_NE(o.Validate().find("distraction_s"), std::string::npos);
  o = {};
  o.min_confidence = 1.5;
  EXPECT_NE(o.Validate().find("min_confidence"), std::string::npos);
  o = {};
  o.vats_away_s = 40.0;
  EXPECT_NE(o.Validate().find("vats_away_s"), std::string::npos);
  o = {};
  o.gaze.roi_ahead_m = -1.0;
  EXPECT_NE(o.Validate().find("gaze"), std::string::npos);
}

TEST(Monitor, DistractionAtThreeSecondsOfAway) {
  Feed f;
  Samples(f, 0, 10, 0.0);    // on the road
  Samples(f, 10, 60, 45.0);  // away from 1.0 s
  EXPECT_NEAR(f.First(Kind::kDistraction), 4.0, kTol) << f.Dump();
  EXPECT_EQ(f.Count(Kind::kDistraction), 1u);  // once per run
  EXPECT_NEAR(f.First(Kind::kWarning, kLow), 4.0, kTol);
  EXPECT_EQ(f.events()[0].level, Level::kInfo);  // the rule row, then the level change
  EXPECT_EQ(f.events()[1].kind, Kind::kWarning);
}

TEST(Monitor, PitchDownIsAwayWhateverTheYaw) {
  Feed f;
  Samples(f, 0, 50, 0.0, -38.0);  // phone on the lap
  EXPECT_NEAR(f.First(Kind::kDistraction), 3.0, kTol) << f.Dump();
}

TEST(Monitor, OneStraySampleDoesNotEndARun) {
  Feed f;
  Samples(f, 10, 25, 45.0);
  Samples(f, 25, 27, 0.0);  // 2.5, 2.6 on the road: 0.1 s < 0.2 s after the stretch's first
  Samples(f, 27, 60, 45.0);
  EXPECT_NEAR(f.First(Kind::kDistraction), 4.0, kTol) << f.Dump();
}

TEST(Monitor, AnOnRoadStretchOfTwoTenthsEndsARun) {
  Feed f;
  Samples(f, 10, 25, 45.0);
  Samples(f, 25, 28, 0.0);  // 2.5 .. 2.7: the run ends at 2.7
  Samples(f, 28, 70, 45.0);  // a new run from 2.8
  EXPECT_NEAR(f.First(Kind::kDistraction), 5.8, kTol) << f.Dump();
}

TEST(Monitor, AGapOfMoreThanHalfASecondEndsARun) {
  Feed gap;
  Samples(gap, 10, 26, 45.0);  // .. 2.5
  Samples(gap, 32, 80, 45.0);  // from 3.2: 0.7 s without a kept sample
  EXPECT_NEAR(gap.First(Kind::kDistraction), 6.2, kTol) << gap.Dump();
  Feed no_gap;  // exactly 0.5 s between kept samples keeps the run
  Samples(no_gap, 10, 26, 45.0);
  Samples(no_gap, 30, 80, 45.0);
  EXPECT_NEAR(no_gap.First(Kind::kDistraction), 4.0, kTol) << no_gap.Dump();
  // Rows that are not kept (no face, low confidence) are a gap too.
  Feed dropped;
  Samples(dropped, 10, 26, 45.0);
  for (int k = 26; k < 32; ++k) dropped.Head(k / 10.0, 45.0, -5.0, 0.2);
  Samples(dropped, 32, 80, 45.0);
  EXPECT_NEAR(dropped.First(Kind::kDistraction), 6.2, kTol) << dropped.Dump();
}

TEST(Monitor, VatsAccumulatesAwayTimeInThirtySeconds) {
  Feed f;
  // Four episodes of 2.5 s away (each under the 3 s distraction) with 1 s on the road between.
  for (int i = 0; i < 5; ++i) {
    Samples(f, 35 * i, 35 * i + 25, 45.0);
    Samples(f, 35 * i + 25, 35 * i + 35, 0.0);
  }
  EXPECT_TRUE(std::isnan(f.First(Kind::kDistraction))) << f.Dump();
  // Away time reaches 10 s when the fourth episode's last sample ends, at 13.0 s.
  EXPECT_NEAR(f.First(Kind::kVats), 13.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kWarning, kLow), 13.0, kTol);
  EXPECT_EQ(f.Count(Kind::kVats), 1u);  // true once until it falls below again
}

TEST(Monitor, VatsForgetsAwayTimeOlderThanTheWindow) {
  Feed f;
  // 2.5 s away every 10 s: at most 7.5 s of away time in any 30 s.
  for (int i = 0; i < 8; ++i) {
    Samples(f, 100 * i, 100 * i + 25, 45.0);
    Samples(f, 100 * i + 25, 100 * i + 100, 0.0);
  }
  EXPECT_EQ(f.Count(Kind::kVats), 0u) << f.Dump();
}

// A pedestrian at x = 10 m walking from y = 8 m toward the ego's path at 1.2 m/s, while the
// driver faces forward (yaw 0); perception at 10 Hz, head at 10 Hz.
void PedestrianIntoPath(Feed& f, int steps) {
  for (int k = 0; k < steps; ++k) {
    const double t = k / 10.0;
    f.Step(t, {Det(ObjectClass::kPedestrian, 10.0, 8.0 - 1.2 * t, 7)});
    f.Head(t, 0.0);
  }
}

TEST(Monitor, UnattendedPedestrianWalkingIntoThePathWhileFacingForward) {
  Feed f;
  PedestrianIntoPath(f, 40);
  EXPECT_NEAR(f.First(Kind::kUnattended), 2.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kWarning, kLow), 2.0, kTol);
  EXPECT_EQ(f.Count(Kind::kDistraction), 0u);
  // A head-only monitor sees a driver facing forward: nothing at all.
  MonitorOptions head_only;
  head_only.policy = Policy::kHeadOnly;
  Feed h(head_only);
  PedestrianIntoPath(h, 40);
  EXPECT_TRUE(h.events().empty()) << h.Dump();
}

TEST(Monitor, AGlanceAtThePedestrianRestartsItsClock) {
  Feed f;
  for (int k = 0; k < 40; ++k) {
    const double t = k / 10.0;
    f.Step(t, {Det(ObjectClass::kPedestrian, 10.0, 8.0, 7)});
    // A glance at it (bearing 38.7 deg) at 1.5 s.
    f.Head(t, k == 15 ? 38.7 : 0.0);
  }
  EXPECT_NEAR(f.First(Kind::kUnattended), 3.5, kTol) << f.Dump();
}

TEST(Monitor, NearestNeighbourFollowsRoadUsersWithoutTrackIds) {
  Feed f;
  for (int k = 0; k < 30; ++k) {
    const double t = k / 10.0;
    // Two id-less pedestrians 3 m apart, walking 0.12 m per step, listed in changing order.
    Detection a = Det(ObjectClass::kPedestrian, 10.0, 2.0 + 0.12 * k);
    Detection b = Det(ObjectClass::kPedestrian, 10.0, -1.0 - 0.12 * k);
    f.Step(t, k % 2 ? std::vector<Detection>{a, b} : std::vector<Detection>{b, a});
    f.Head(t, -45.0, -5.0);  // looking right at nothing: away, but we count unattended
  }
  EXPECT_EQ(f.Count(Kind::kUnattended), 2u) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kUnattended), 2.0, kTol);
}

TEST(Monitor, AParkedVehicleIsNotUnattendedButAMovingOneIs) {
  // A parked car on the left and an oncoming car on the right (x = 15 m at 0 s, y = -6 m),
  // the driver facing forward: neither within 10 deg of the head.
  for (double speed : {0.8, 3.0}) {
    Feed f;
    for (int k = 0; k < 40; ++k) {
      const double t = k / 10.0;
      f.Step(t, {Det(ObjectClass::kVehicle, 12.0, 6.0, 1),
                 Det(ObjectClass::kVehicle, 15.0 - speed * t, -6.0, 2)});
      f.Head(t, 0.0);
    }
    if (speed < 1.5) {
      EXPECT_EQ(f.Count(Kind::kUnattended), 0u) << f.Dump();  // 0.8 m/s is not moving
    } else {
      // Moving from 0.5 s on (the speed needs 0.5 s of track), so unattended 2 s later.
      EXPECT_EQ(f.Count(Kind::kUnattended), 1u) << f.Dump();
      EXPECT_NEAR(f.First(Kind::kUnattended), 2.5, kTol) << f.Dump();
    }
  }
}

TEST(Monitor, AMovingVehicleCountsOnlyWhileTheEgoIsAtASite) {
  Site site;
  site.name = "junction";
  site.rings.push_back(Polygon{{{100, -10}, {120, -10}, {120, 10}, {100, 10}}});
  site.bounds = BoundingBox(site.rings[0]);
  for (double ego_x : {0.0, 110.0}) {
    Feed f({}, {site});
    for (int k = 0; k < 40; ++k) {
      const double t = k / 10.0;
      ASSERT_TRUE(f.monitor().OnEgo(EgoPose{t, ego_x, 0.0, 0.0, 0.0}).ok());
      f.Step(t, {Det(ObjectClass::kVehicle, 15.0 - 3.0 * t, -6.0, 2)});
      f.Head(t, 0.0);
    }
    EXPECT_EQ(f.Count(Kind::kUnattended), ego_x > 50 ? 1u : 0u) << ego_x << "\n" << f.Dump();
  }
}

TEST(Monitor, AHeadTurnedFortyDegreesAtACrossingCyclistIsNotAway) {
  for (Policy policy : {Policy::kObjectAware, Policy::kHeadOnly}) {
    MonitorOptions o;
    o.policy = policy;
    Feed f(o);
    // The cyclist at x = 10 m crosses from y = 8.4 m (40 deg) at 1 m/s; head at 30 Hz follows.
    for (int k = 0; k < 150; ++k) {
      const double t = k / 30.0;
      if (k % 3 == 0) f.Step(t, {Det(ObjectClass::kCyclist, 10.0, 8.4 - 1.0 * t, 3)});
      f.Head(t, RadToDeg(std::atan2(8.4 - 1.0 * t, 10.0)));
    }
    if (policy == Policy::kObjectAware) {
      EXPECT_TRUE(f.events().empty()) << f.Dump();
    } else {
      EXPECT_NEAR(f.First(Kind::kDistraction), 3.0, kTol) << f.Dump();
    }
  }
}

TEST(Monitor, StrictGlancesDoNotExcuseAStareAtAParkedCar) {
  for (bool strict : {false, true}) {
    MonitorOptions o;
    o.excuse_relevant_only = strict;
    Feed f(o);
    for (int k = 0; k < 50; ++k) {
      const double t = k / 10.0;
      f.Step(t, {Det(ObjectClass::kVehicle, 10.0, 8.4, 4)});  // parked, 40 deg left
      f.Head(t, 40.0);
    }
    // M11 takes any road user in the ROI; the strict option only those that matter.
    EXPECT_EQ(f.Count(Kind::kDistraction), strict ? 1u : 0u) << strict << "\n" << f.Dump();
  }
}

TEST(Monitor, AStalePerceptionStepDoesNotMakeATurnedHeadAttention) {
  Feed f;
  f.Step(0.0, {Det(ObjectClass::kCyclist, 10.0, 8.4, 3)});  // then perception goes silent
  for (int k = 0; k < 50; ++k) f.Head(k / 10.0, 40.0);
  // Samples up to 0.5 s after the step look at the cyclist; the run starts at 0.6 s.
  EXPECT_NEAR(f.First(Kind::kDistraction), 3.6, kTol) << f.Dump();
}

TEST(Monitor, FaceLostIsUnavailableThenRestoredNeverDistraction) {
  Feed f;
  Samples(f, 0, 21, 0.0);  // last kept sample at 2.0
  // The driver turns far away: rows without a face (no yaw) until 5.0.
  for (int k = 21; k < 50; ++k) f.Head(k / 10.0, kNaN, kNaN, 0.0);
  Samples(f, 50, 60, 0.0);
  EXPECT_NEAR(f.First(Kind::kUnavailable), 4.0, kTol) << f.Dump();  // the timer's own time
  EXPECT_NEAR(f.First(Kind::kRestored), 5.0, kTol);
  EXPECT_NEAR(f.First(Kind::kWarning, kLow), 4.0, kTol);
  EXPECT_EQ(f.Count(Kind::kDistraction), 0u);
}

TEST(Monitor, UnavailableFiresWhenTheStreamPassesTheTimerAndNotAtTheEnd) {
  Feed f;
  Samples(f, 0, 21, 0.0);
  f.Advance(3.9);
  EXPECT_EQ(f.Count(Kind::kUnavailable), 0u);
  f.Advance(4.0);  // reaching the timer is not passing it
  EXPECT_EQ(f.Count(Kind::kUnavailable), 0u);
  f.Step(4.05, {});  // any input passes it
  EXPECT_NEAR(f.First(Kind::kUnavailable), 4.0, kTol) << f.Dump();
  EXPECT_EQ(f.Count(Kind::kUnavailable), 1u);
  f.Advance(10.0);
  EXPECT_EQ(f.Count(Kind::kUnavailable), 1u);  // once until restored
}

TEST(Monitor, EscalatesToHighWhenNotAnsweredWithinThreeSeconds) {
  Feed f;
  Samples(f, 10, 65, 45.0);  // away 1.0 .. 6.4: distraction at 4.0
  Samples(f, 65, 120, 0.0);  // back at 6.5: on the road 1 s only at 7.5 > 4.0 + 3.0
  EXPECT_NEAR(f.First(Kind::kDistraction), 4.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kWarning, kHigh), 7.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kReset), 9.5, kTol) << f.Dump();  // 3 s after 6.5
}

TEST(Monitor, AnAnsweredWarningStaysLowAndResetsAfterThreeSecondsOnTheRoad) {
  Feed f;
  Samples(f, 10, 50, 45.0);  // away 1.0 .. 4.9
  Samples(f, 50, 100, 0.0);  // back at 5.0: answered at 6.0 < 7.0
  EXPECT_NEAR(f.First(Kind::kWarning, kLow), 4.0, kTol) << f.Dump();
  EXPECT_TRUE(std::isnan(f.First(Kind::kWarning, kHigh))) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kReset), 8.0, kTol) << f.Dump();
  EXPECT_EQ(f.Count(Kind::kReset), 1u);
  EXPECT_EQ(f.monitor().state().level, Level::kInfo);
}

TEST(Monitor, EscalatesToHighWhenASecondKindJoins) {
  Feed f;
  for (int k = 0; k < 60; ++k) {
    const double t = k / 10.0;
    // A pedestrian on the left from 3.0 s while the driver looks right from 1.0 s.
    if (k >= 30) {
      f.Step(t, {Det(ObjectClass::kPedestrian, 10.0, 5.0, 9)});
    } else {
      f.Step(t, {});
    }
    f.Head(t, k >= 10 ? -45.0 : 0.0);
  }
  EXPECT_NEAR(f.First(Kind::kWarning, kLow), 4.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kUnattended), 5.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kWarning, kHigh), 5.0, kTol) << f.Dump();
}

TEST(Monitor, ResetWaitsForAGlanceAtEveryUnattendedRoadUser) {
  Feed f;
  for (int k = 0; k < 120; ++k) {
    const double t = k / 10.0;
    // A pedestrian at bearing 38.7 deg until 7.9 s; the driver faces forward, one glance at 7 s.
    if (k < 80) {
      f.Step(t, {Det(ObjectClass::kPedestrian, 10.0, 8.0, 7)});
    } else {
      f.Step(t, {});
    }
    f.Head(t, k == 70 ? 38.7 : 0.0);
  }
  EXPECT_NEAR(f.First(Kind::kUnattended), 2.0, kTol) << f.Dump();
  EXPECT_NEAR(f.First(Kind::kWarning, kHigh), 5.0, kTol) << f.Dump();  // not answered
  EXPECT_NEAR(f.First(Kind::kReset), 10.0, kTol) << f.Dump();          // 3 s after the glance
  EXPECT_EQ(f.Count(Kind::kUnattended), 1u);
}

TEST(Monitor, InputsOutOfTimeOrderAreAnError) {
  Monitor m(MonitorOptions{}, {}, {});
  HeadSample h;
  h.t = 2.0;
  h.yaw_deg = 0.0;
  ASSERT_TRUE(m.OnHead(h).ok());
  h.t = 1.0;
  EXPECT_FALSE(m.OnHead(h).ok());
  Detection d;
  d.t = 3.0;
  EXPECT_FALSE(m.OnPerception(2.5, std::vector<Detection>{d}).ok());  // a row of another time
}

// --- Replays of simulated drives ----------------------------------------------------------

// A short simulated drive with phone and daydream laps, written once.
class ReplayTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    sim::StudyOptions o;
    o.seed = 5;
    o.drivers = {{"T",
                  {{1, false, true, sim::Behaviour::kPhone},
                   {2, false, true, sim::Behaviour::kLookAway},
                   {3, true, true, sim::Behaviour::kAttentive}}}};
    auto s = sim::WriteStudy(dir_->Sub("sim"), o);
    ASSERT_TRUE(s.ok()) << s.status().message();
    drive_ = s->drive_dirs[0];
    sites_ = s->sites_path;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string ReplayFolder(const std::string& folder, const MonitorOptions& o) {
    std::string out;
    auto r = ReplayDrive(folder, o, {}, {}, [&](const std::vector<MonitorEvent>& ev) {
      for (const auto& e : ev) out += FormatEvent(e) + "\n";
      return Status::Ok();
    });
    EXPECT_TRUE(r.ok()) << r.status().message();
    return out;
  }
  static ScratchDir* dir_;
  static std::string drive_, sites_;
};
ScratchDir* ReplayTest::dir_ = nullptr;
std::string ReplayTest::drive_, ReplayTest::sites_;

TEST_F(ReplayTest, PhoneLapsGiveDistractionsAndTwoReplaysAreIdentical) {
  const std::string a = ReplayFolder(drive_, {});
  const std::string b = ReplayFolder(drive_, {});
  EXPECT_EQ(a, b);
  EXPECT_NE(a.find(",distraction,"), std::string::npos) << a;
}

TEST_F(ReplayTest, AnInMemoryDriveReplaysLikeItsFolder) {
  auto drive = io::ReadDriveFolder(drive_);
  ASSERT_TRUE(drive.ok()) << drive.status().message();
  DriveItems items(*drive);
  std::string out;
  auto r = monitor::Replay(items, {}, {}, drive->meta.eye_point_m, {},
                  [&](const std::vector<MonitorEvent>& ev) {
                    for (const auto& e : ev) out += FormatEvent(e) + "\n";
                    return Status::Ok();
                  });
  ASSERT_TRUE(r.ok()) << r.status().message();
  size_t steps = 0;
  for (size_t i = 0; i < drive->objects.size(); ++i) {
    steps += i == 0 || drive->objects[i].t != drive->objects[i - 1].t;
  }
  EXPECT_EQ(r->messages, drive->head.size() + drive->ego.size() + steps);
  EXPECT_EQ(out, ReplayFolder(drive_, {}));
}

TEST_F(ReplayTest, TruncatingTheInputLeavesEarlierEventsUnchanged) {
  auto stream = DriveStream::Open(drive_);
  ASSERT_TRUE(stream.ok()) << stream.status().message();
  std::vector<StreamItem> items;
  StreamItem it;
  while ((*stream)->Next(&it)) items.push_back(it);
  ASSERT_TRUE((*stream)->status().ok()) << (*stream)->status().message();
  ASSERT_GT(items.size(), 1000u);
  auto run = [&](size_t n) {
    auto meta = io::ReadDriveMeta(drive_);
    Monitor m(MonitorOptions{}, {}, meta->eye_point_m);
    std::vector<std::string> out;
    for (size_t i = 0; i < n; ++i) {
      const StreamItem& s = items[i];
      Status st = s.type == StreamItem::Type::kHead   ? m.OnHead(s.head)
                  : s.type == StreamItem::Type::kEgo  ? m.OnEgo(s.ego)
                                                      : m.OnPerception(s.t, s.step);
      EXPECT_TRUE(st.ok());
      for (const auto& e : m.TakeEvents()) out.push_back(FormatEvent(e));
    }
    return out;
  };
  const std::vector<std::string> full = run(items.size());
  ASSERT_GT(full.size(), 4u);
  for (size_t cut : {items.size() / 7, items.size() / 3, items.size() / 2, items.size() * 5 / 6}) {
    // Cut after every item of one time.
    while (cut + 1 < items.size() && items[cut + 1].t == items[cut].t) ++cut;
    const double t_cut = items[cut].t;
    const std::vector<std::string> part = run(cut + 1);
    ASSERT_LE(part.size(), full.size());
    for (size_t i = 0; i < part.size(); ++i) EXPECT_EQ(part[i], full[i]);
    for (size_t i = part.size(); i < full.size(); ++i) {
      EXPECT_GE(std::stod(full[i]), t_cut - kTol) << full[i];  // only later decisions differ
    }
  }
}

TEST(Replay, RealtimeIsPacedByTheDataClockAndDecidesTheSame) {
  ScratchDir dir;
  std::string head = "t,yaw_deg,pitch_deg\n", objects = "t,class,id,x_m,y_m\n";
  for (int k = 0; k < 45; ++k) {  // 1.5 s at 30 Hz: away from 0.1 s, pitch down
    head += fmt::format("{:.4f},0,{}\n", 100.0 + k / 30.0, k >= 3 ? -40 : -5);
  }
  for (int k = 0; k < 15; ++k) objects += fmt::format("{:.4f},car,1,10,2\n", 100.0 + k / 10.0);
  dir.Write("d/head.csv", head);
  dir.Write("d/objects.csv", objects);
  dir.Write("d/ego.csv", "t,x_m,y_m,heading_rad\n100,0,0,0\n");
  MonitorOptions o;
  o.distraction_s = 1.0;
  std::string fast, paced;
  auto sink = [](std::string* out) {
    return [out](const std::vector<MonitorEvent>& ev) {
      for (const auto& e : ev) *out += FormatEvent(e) + "\n";
      return Status::Ok();
    };
  };
  auto a = ReplayDrive(dir.Sub("d"), o, {}, {}, sink(&fast));
  ASSERT_TRUE(a.ok()) << a.status().message();
  ReplayOptions realtime;
  realtime.realtime = true;
  realtime.speed = 3.0;  // 1.47 s of data in >= 0.49 s
  auto b = ReplayDrive(dir.Sub("d"), o, {}, realtime, sink(&paced));
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_GE(b->wall_s, (b->last_t - b->first_t) / 3.0 - 1e-3);
  EXPECT_EQ(a->messages, 45u + 15u + 1u);
  EXPECT_EQ(fast, paced);
  EXPECT_NE(fast.find(",distraction,"), std::string::npos) << fast;
}

// --- The command line ---------------------------------------------------------------------

struct CliRun {
  int exit_code = -1;
  std::string output;
};

CliRun Heed(const ScratchDir& dir, const std::string& args) {
  const std::string log = dir.Sub("heed.log");
  const std::string cmd = std::string(HEED_BINARY) + " " + args + " >" + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadFile(log)};
}

TEST_F(ReplayTest, CliWritesEventsAndStatsDeterministically) {
  ScratchDir out;
  const std::string args = drive_ + " --sites " + sites_ + " -q --stats " + out.Sub("s.json");
  CliRun a = Heed(out, "monitor " + args + " --events " + out.Sub("a.csv"));
  ASSERT_EQ(a.exit_code, 0) << a.output;
  CliRun b = Heed(out, "monitor " + args + " --events " + out.Sub("b.csv"));
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const std::string ea = ReadFile(out.Sub("a.csv"));
  EXPECT_EQ(ea.rfind("t,level,kind,detail\n", 0), 0u);
  EXPECT_GT(std::count(ea.begin(), ea.end(), '\n'), 2);
  EXPECT_EQ(ea, ReadFile(out.Sub("b.csv")));
  const std::string stats = ReadFile(out.Sub("s.json"));
  EXPECT_NE(stats.find("\"messages\""), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"p99\""), std::string::npos) << stats;
  // The head-only policy knows no road users: never `unattended`.
  CliRun h = Heed(out, "monitor " + args + " --policy head-only --events " + out.Sub("h.csv"));
  ASSERT_EQ(h.exit_code, 0) << h.output;
  const std::string eh = ReadFile(out.Sub("h.csv"));
  EXPECT_NE(eh.find(",distraction,"), std::string::npos);
  EXPECT_EQ(eh.find(",unattended,"), std::string::npos);
  EXPECT_NE(ea, eh);
  CliRun bad = Heed(out, "monitor " + args + " --policy eyes-only --events " + out.Sub("x.csv"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_FALSE(fs::exists(out.Sub("x.csv")));
}

TEST(MonitorCli, ARecordingReplaysLikeItsDriveFolder) {
  ScratchDir dir;
  for (const char* format : {"folder", "bag", "mcap"}) {
    CliRun sim = Heed(dir, fmt::format("simulate --quiet --hard --seed 3 --format {} --out {}",
                                       format, dir.Sub(format)));
    ASSERT_EQ(sim.exit_code, 0) << sim.output;
  }
  CliRun f = Heed(dir, "monitor -q " + dir.Sub("folder/drive_A") + " --events " + dir.Sub("f.csv"));
  ASSERT_EQ(f.exit_code, 0) << f.output;
  const std::string folder = ReadFile(dir.Sub("f.csv"));
  EXPECT_GT(std::count(folder.begin(), folder.end(), '\n'), 1) << folder;
  for (const char* format : {"bag", "mcap"}) {
    const std::string events = dir.Sub(fmt::format("{}.csv", format));
    CliRun r = Heed(dir, fmt::format("monitor -q {}/drive_A.{} --topics {}/topics.yaml --events {}",
                                     dir.Sub(format), format, dir.Sub(format), events));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(ReadFile(events), folder) << format;
  }
  // Without the topic map: one line, exit 2, nothing written.
  CliRun no_map =
      Heed(dir, "monitor " + dir.Sub("bag/drive_A.bag") + " --events " + dir.Sub("x.csv"));
  EXPECT_EQ(no_map.exit_code, 2) << no_map.output;
  EXPECT_EQ(std::count(no_map.output.begin(), no_map.output.end(), '\n'), 1) << no_map.output;
  EXPECT_FALSE(fs::exists(dir.Sub("x.csv")));
}

TEST(MonitorCli, BadInputIsOneLineExitTwoAndNothingWritten) {
  ScratchDir dir;
  const std::string events = dir.Sub("events.csv");
  CliRun missing = Heed(dir, "monitor " + dir.Sub("nope") + " --events " + events);
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_EQ(std::count(missing.output.begin(), missing.output.end(), '\n'), 1) << missing.output;
  EXPECT_NE(missing.output.find("nope"), std::string::npos);
  EXPECT_FALSE(fs::exists(events));

  // A drive whose head.csv goes back in time at line 4, after some good rows.
  const std::string drive = dir.Sub("bad");
  dir.Write("bad/head.csv", "t,yaw_deg\n1.0,0\n1.1,0\n1.05,0\n");
  dir.Write("bad/objects.csv", "t,class,x_m,y_m\n1.0,car,5,1\n");
  dir.Write("bad/ego.csv", "t,x_m,y_m,heading_rad\n1.0,0,0,0\n");
  CliRun bad =
      Heed(dir, "monitor " + drive + " --events " + events + " --stats " + dir.Sub("s.json"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  EXPECT_NE(bad.output.find("head.csv:4"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(events));
  EXPECT_FALSE(fs::exists(dir.Sub("s.json")));
  for (const auto& e : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(e.path().filename().string().find(".events"), std::string::npos) << e.path();
  }

  // A bad number in objects.csv.
  dir.Write("bad/head.csv", "t,yaw_deg\n1.0,0\n1.1,0\n");
  dir.Write("bad/objects.csv", "t,class,x_m,y_m\n1.0,car,5,1\n1.1,car,five,1\n");
  CliRun num = Heed(dir, "monitor " + drive + " --events " + events);
  EXPECT_EQ(num.exit_code, 2) << num.output;
  EXPECT_NE(num.output.find("objects.csv:3: column 'x_m'"), std::string::npos) << num.output;
  EXPECT_FALSE(fs::exists(events));

  // A bad dashboard address.
  dir.Write("bad/objects.csv", "t,class,x_m,y_m\n1.0,car,5,1\n");
  CliRun serve =
      Heed(dir, "monitor " + drive + " --events " + events + " --serve 127.0.0.1:99999");
  EXPECT_EQ(serve.exit_code, 2) << serve.output;
  EXPECT_NE(serve.output.find("--serve"), std::string::npos) << serve.output;
  EXPECT_FALSE(fs::exists(events));
}

// `--ros` (the live node) checks its arguments and the topic map before it contacts a master:
// one line, a non-zero exit, nothing written.
TEST(MonitorCli, RosBadArguments_badarg) {
  ScratchDir dir;
  const std::string events = dir.Sub("events.csv");
  dir.Write("images.yaml", "head: {images: /driver_cam/image}\n");
  dir.Write("ok.yaml", "head: {pose: /head}\n");
  // Bad arguments exit 2; a topic map that does not exist is an I/O error, 4.
  const std::vector<std::pair<std::string, int>> cases = {
      {"monitor --ros --events " + events, 2},
      {"monitor --ros " + dir.Sub("ok.yaml") + " --topics " + dir.Sub("ok.yaml") + " --events " +
           events,
       2},
      {"monitor --ros --topics " + dir.Sub("images.yaml") + " --events " + events, 2},
      {"monitor --ros --topics " + dir.Sub("nope.yaml") + " --events " + events, 4},
      {"monitor --events " + events, 2},
  };
  for (const auto& [args, code] : cases) {
    CliRun r = Heed(dir, args);
    EXPECT_EQ(r.exit_code, code) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(events)) << args;
  }
  CliRun images = Heed(dir, "monitor --ros --topics " + dir.Sub("images.yaml") + " --events " +
                                events);
  EXPECT_NE(images.output.find("key 'head.images'"), std::string::npos) << images.output;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(e.path().filename().string().find(".events"), std::string::npos) << e.path();
  }
}

}  // namespace
}  // namespace heed::monitor
