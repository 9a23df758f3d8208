#include "heed/attention/evidence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <random>

#include "heed/attention/conditioning.h"
#include "heed/core/angles.h"

namespace heed::attention {
namespace {

// A hand-built scene: the ego drives along the map x axis at `speed` m/s (heading 0), the head
// yaw follows yaw_deg(t) at 30 Hz, road users are at world positions pos(t) seen at 10 Hz.
struct Scene {
  double speed = 0.0;
  double turn_rate_dps = 0.0;  // > 0: the ego drives a left-hand arc
  double duration = 10.0;
  double head_hz = 30.0;
  // > 0: the head is measured with this white noise (deg) and conditioned as in the pipeline
  // (docs/method.md M3), instead of being given exactly.
  double raw_noise_deg = 0.0;
  double raw_outlier_rate = 0.0;  // and this share of samples off by 10-40 deg
  unsigned seed = 1;
  std::function<double(double)> yaw_deg = [](double) { return 0.0; };
  std::function<double(double)> pitch_deg = [](double) { return -5.0; };
  struct Object {
    int64_t id;
    ObjectClass cls;
    std::function<Vec2(double)> pos;  // map frame
  };
  std::vector<Object> objects;

  std::vector<EgoPose> ego;
  ConditionedHead head;
  std::vector<DetectionGaze> detections;
  std::vector<double> down, pitched;

  EgoPose EgoAtTime(double t) const {
    if (turn_rate_dps == 0.0) return {t, speed * t, 0.0, 0.0, speed};
    const double w = DegToRad(turn_rate_dps), r = speed / w, h = w * t;
    return {t, r * std::sin(h), r * (1 - std::cos(h)), h, speed};
  }
  void Build() {
    // The ego drives on 5 s past the case, so that the path ahead is known to its end.
    for (double t = 0; t <= duration + 5 + 1e-9; t += 0.1) ego.push_back(EgoAtTime(t));
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, raw_noise_deg > 0 ? raw_noise_deg : 1.0);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<HeadSample> raw;
    for (double t = 0; t <= duration + 1e-9; t += 1.0 / head_hz) {
      if (raw_noise_deg > 0) {
        double y = yaw_deg(t) + noise(rng);
        if (u01(rng) < raw_outlier_rate) y += (u01(rng) < 0.5 ? -1 : 1) * (10 + 30 * u01(rng));
        raw.push_back({t, y, pitch_deg(t), 0.0, 1.0});
      } else {
        head.t.push_back(t);
        head.yaw_rad.push_back(DegToRad(yaw_deg(t)));
      }
      pitched.push_back(t);
      if (pitch_deg(t) < -25.0) down.push_back(t);
    }
    if (raw_noise_deg > 0) head = ConditionHeadYaw(raw, HeadConditioningOptions{});
    const GazeOptions g;
    HeadSampler sampler(head);
    for (double t = 0; t <= duration + 1e-9; t += 0.1) {
      for (const Object& o : objects) {
        const Vec2 p = o.pos(t);
        Detection d;
        d.t = t;
        d.cls = o.cls;
        d.id = o.id;
        const Vec2 v = VehicleFromMap(EgoAtTime(t), p);
        d.x_m = v.x;
        d.y_m = v.y;
        CaseMetrics m;
        detections.push_back(EvaluateDetection(d, 0, {0, 0}, sampler, g, &m));
      }
    }
  }
  CaseEvidence Evidence(const EvidenceOptions& o = {}) {
    Build();
    const HeadContext ctx(down, pitched, head, ego, o);
    return ComputeCaseEvidence(detections, ego, ctx, 0.0, duration, o);
  }
};

TEST(EvidenceTest, PedestrianLookedAtAfterOneAndAHalfSeconds) {
  Scene s;
  s.duration = 4.0;
  // A pedestrian standing 10 m ahead, 3.6 m to the left (bearing 19.8 deg); the driver looks
  // ahead, then turns to the pedestrian at t = 1.5 s.
  s.objects.push_back({7, ObjectClass::kPedestrian, [](double) { return Vec2{10.0, 3.6}; }});
  s.yaw_deg = [](double t) { return t < 1.5 ? 0.0 : 19.8; };
  const CaseEvidence ev = s.Evidence();
  ASSERT_EQ(ev.objects.size(), 1u);
  const ObjectEvidence& o = ev.objects[0];
  EXPECT_TRUE(o.looked_at);
  EXPECT_NEAR(o.time_to_first_glance_s, 1.5, 0.11);
  EXPECT_NEAR(o.unobserved_s, 1.5, 0.11);
  EXPECT_NEAR(o.fv_s, 2.5, 0.15);  // in FV from 1.5 s to 4 s
  EXPECT_EQ(o.side, 1);
  // A standing pedestrian off the path: twice a vehicle, scaled by proximity.
  EXPECT_NEAR(o.relevance, 2.0 * 10.0 / (10.0 + std::hypot(10.0, 3.6)), 1e-6);
}

TEST(EvidenceTest, FacingForwardPastParkedCarsIsNotLooking) {
  Scene s;
  s.speed = 5.0;
  s.duration = 12.0;
  for (int k = 0; k < 6; ++k) {
    const double x = 20.0 + 10.0 * k;
    s.objects.push_back({100 + k, ObjectClass::kVehicle, [x](double) { return Vec2{x, 3.0}; }});
  }
  s.yaw_deg = [](double) { return 0.3; };  // the head stays on the road ahead
  const CaseEvidence ev = s.Evidence();
  ASSERT_GE(ev.objects.size(), 4u);
  EXPECT_GT(ev.forward_hold_share, 0.9);
  size_t seen_in_zones = 0;
  for (const auto& o : ev.objects) {
    seen_in_zones += (o.fv_s + o.pv_s) > 0 ? 1 : 0;
    EXPECT_FALSE(o.looked_at) << o.id;  // aligned by chance, not looked at
    EXPECT_EQ(o.pursuit_s, 0.0);
    EXPECT_NEAR(o.speed_mps, 0.0, 0.05);  // parked
  }
  EXPECT_GT(seen_in_zones, 0u);  // the paper's metric would count these as observed
  EXPECT_LT(ev.evidence, 0.1);
}

TEST(EvidenceTest, PursuitOfACrossingCar) {
  Scene s;
  s.duration = 4.0;
  // A car crossing 10 m ahead from right to left at 4 m/s; the head follows its bearing.
  auto pos = [](double t) { return Vec2{10.0, -8.0 + 4.0 * t}; };
  s.objects.push_back({5, ObjectClass::kVehicle, pos});
  s.yaw_deg = [pos](double t) {
    const Vec2 p = pos(t);
    return RadToDeg(std::atan2(p.y, p.x));
  };
  const CaseEvidence ev = s.Evidence();
  ASSERT_EQ(ev.objects.size(), 1u);
  const ObjectEvidence& o = ev.objects[0];
  EXPECT_GT(o.pursuit_s, 3.0);
  EXPECT_TRUE(o.looked_at);
  EXPECT_NEAR(o.time_to_first_glance_s, 0.0, 1e-9);
  EXPECT_NEAR(o.speed_mps, 4.0, 0.1);  // moving in the map frame
  EXPECT_NEAR(ev.pursuit_share, 1.0, 1e-9);
  EXPECT_EQ(ev.forward_hold_share, 0.0);  // the head never holds still
}

TEST(EvidenceTest, HeadDownIsNotLooking) {
  Scene s;
  s.duration = 4.0;
  s.objects.push_back({9, ObjectClass::kVehicle, [](double) { return Vec2{12.0, 0.5}; }});
  s.pitch_deg = [](double) { return -40.0; };  // looking at a phone, yaw near 0
  const CaseEvidence ev = s.Evidence();        // eyes_up decides in both decisions
  ASSERT_EQ(ev.objects.size(), 1u);
  EXPECT_GT(ev.objects[0].fv_s, 3.0);     // the head points at it ...
  EXPECT_FALSE(ev.objects[0].looked_at);  // ... but the eyes are down
  EXPECT_NEAR(ev.head_down_share, 1.0, 1e-9);
  EXPECT_EQ(ev.limiting, "eyes_up");
}

TEST(EvidenceTest, OneSideOnlyFailsBothWays) {
  Scene s;
  s.duration = 8.0;
  s.objects.push_back({1, ObjectClass::kPedestrian, [](double) { return Vec2{8.0, 5.0}; }});
  s.objects.push_back({2, ObjectClass::kPedestrian, [](double) { return Vec2{8.0, -5.0}; }});
  const double left = RadToDeg(std::atan2(5.0, 8.0));
  s.yaw_deg = [left](double t) { return std::fmod(t, 2.0) < 1.0 ? left : 0.0; };
  const CaseEvidence ev = s.Evidence();
  EXPECT_GT(ev.look_left_share, 0.3);
  EXPECT_EQ(ev.look_right_share, 0.0);
  EXPECT_NEAR(ev.evidence_right, 0.0, 1e-9);
  EXPECT_NEAR(ev.evidence_left, 1.0, 1e-9);
}

// --- Engagement with the scene (the default decision) ----------------------------------------

double BearingDeg(Vec2 p) { return RadToDeg(std::atan2(p.y, p.x)); }

TEST(EngagementTest, GlancesSpreadOverRoadUsersAreEngagement) {
  Scene s;
  s.duration = 12.0;
  // Three standing pedestrians; the head goes ahead (1 s) and to one of them (0.8 s) in turn,
  // more often to the left ones than to the right one.
  const Vec2 p[3] = {{10.0, 4.0}, {12.0, 6.0}, {9.0, -3.0}};
  for (int k = 0; k < 3; ++k) {
    s.objects.push_back({20 + k, ObjectClass::kPedestrian, [q = p[k]](double) { return q; }});
  }
  s.yaw_deg = [p](double t) {
    const int slot = static_cast<int>(t / 1.8);
    if (std::fmod(t, 1.8) < 1.0) return 0.0;
    const int who[4] = {0, 1, 0, 2};
    return BearingDeg(p[who[slot % 4]]);
  };
  const CaseEvidence ev = s.Evidence();
  EXPECT_EQ(ev.users_present, 3u);
  EXPECT_EQ(ev.users_glanced, 3u);
  EXPECT_NEAR(ev.engaged_share, 0.8 / 1.8, 0.06);
  EXPECT_NEAR(ev.glance_rate_per_min, 60.0 / 1.8, 3.0);
  EXPECT_LT(ev.rest_share, 0.01);
  EXPECT_EQ(ev.still_off_share, 0.0);
  EXPECT_GT(ev.shift_rate_per_min, 50.0);  // two shifts every 1.8 s
  EXPECT_FALSE(ev.both_sides_demanded);    // nobody moves: no crossing traffic to check
  EXPECT_GE(ev.attention_score, 0.5) << ev.limiting;
}

// The road ahead and pedestrians left and right in turn, `slot_s` a target (their lateral
// offsets scaled by `lateral_scale`), over 14 s: reached by 0.1 s saccades, or (drowsy) by a
// head that drifts after them with a 1.5 s lag.
Scene TargetsScene(bool drowsy, double lateral_scale = 1.0, double slot_s = 1.2) {
  Scene s;
  s.duration = 14.0;
  const Vec2 p[3] = {
      {10.0, 6.0 * lateral_scale}, {9.0, -5.0 * lateral_scale}, {12.0, 8.0 * lateral_scale}};
  for (int k = 0; k < 3; ++k) {
    s.objects.push_back({30 + k, ObjectClass::kPedestrian, [q = p[k]](double) { return q; }});
  }
  const double b[3] = {BearingDeg(p[0]), BearingDeg(p[1]), BearingDeg(p[2])};
  auto target = [b, slot_s](double t) {
    const int slot = static_cast<int>(t / slot_s);
    return slot % 2 == 0 ? 0.0 : b[(slot / 2) % 3];
  };
  if (drowsy) {  // first-order lag, integrated at 300 Hz
    auto lagged = std::make_shared<std::vector<double>>();
    double h = 0;
    for (double t = 0; t <= s.duration + 0.1; t += 1.0 / 300) {
      h += (target(t) - h) * (1.0 / 300) / 1.5;
      lagged->push_back(h);
    }
    s.yaw_deg = [lagged](double t) { return (*lagged)[static_cast<size_t>(t * 300)]; };
  } else {
    s.yaw_deg = [target, slot_s](double t) {
      const double t0 = std::floor(t / slot_s) * slot_s;
      const double from = target(std::max(0.0, t0 - 0.01));
      const double u = std::clamp((t - t0) / 0.1, 0.0, 1.0);
      return from + u * (target(t) - from);
    };
  }
  return s;
}

// The same sequence of targets reached once by saccades and once by a drowsy drifting head.
TEST(EngagementTest, SaccadesBetweenTargetsPassASlowDriftDoesNot) {
  const CaseEvidence quick = TargetsScene(false).Evidence(), slow = TargetsScene(true).Evidence();
  EXPECT_GT(quick.saccade_share, 0.7);
  EXPECT_LT(slow.saccade_share, 0.3);
  EXPECT_GE(quick.attention_score, 0.5) << quick.limiting;
  EXPECT_LT(slow.attention_score, 0.5);
  // A still head makes no travel at all: nothing to judge, the component passes.
  Scene still;
  still.yaw_deg = [](double) { return 0.0; };
  EXPECT_EQ(still.Evidence().saccade_share, 1.0);
}

// The head's measurement noise is measured from the conditioned yaw, not from how the head
// moves: saccades and a slow sweep measured exactly give (almost) none.
TEST(EngagementTest, HeadNoiseIsMeasuredNotTheHeadsMovement) {
  Scene exact = TargetsScene(false);
  EXPECT_LT(exact.Evidence().head_noise_deg, 0.05);
  Scene sweep;
  sweep.yaw_deg = [](double t) { return 40.0 * std::sin(t / 2.0); };
  EXPECT_LT(sweep.Evidence().head_noise_deg, 0.05);
  double at[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    Scene s = TargetsScene(false);
    s.head_hz = 15.0;
    s.raw_noise_deg = k == 0 ? 2.0 : 4.0;
    at[k] = s.Evidence().head_noise_deg;
  }
  EXPECT_GT(at[0], 0.3);
  EXPECT_NEAR(at[1] / at[0], 2.0, 0.4);  // proportional to the noise
}

// A noisy head: a stare into an empty direction stays one still hold, and the noise's jitter
// does not count as slow head travel between saccades.
TEST(EngagementTest, NoiseNeitherBreaksAStareNorPassesForSlowTravel) {
  EvidenceOptions plain;
  plain.hold_noise_k = 0.0;
  plain.travel_noise_k = 0.0;
  // Stares of 2.6 s at 16 deg every 5 s, 15 s, five noise draws.
  double still = 0, still_plain = 0;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    auto stare = [&](const EvidenceOptions& o) {
      Scene s;
      s.duration = 15.0;
      s.head_hz = 15.0;
      s.raw_noise_deg = 4.0;
      s.seed = seed;
      s.objects.push_back({1, ObjectClass::kPedestrian, [](double) { return Vec2{10.0, -3.0}; }});
      s.yaw_deg = [](double t) { return std::fmod(t, 5.0) < 2.6 ? 16.0 : 0.0; };
      return s.Evidence(o);
    };
    still += stare(EvidenceOptions{}).still_off_share / 5;
    still_plain += stare(plain).still_off_share / 5;
  }
  EXPECT_GT(still, 0.45);                // each stare one still hold (0.52 at most)
  EXPECT_LT(still_plain, still - 0.05);  // the noise breaks some into pieces under 2 s
  // Saccades of 9-19 deg between a road user and the road ahead every 2.4 s, five draws.
  double sacc = 0, sacc_plain = 0;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    auto quick = [&](const EvidenceOptions& o) {
      Scene s = TargetsScene(false, 0.5, 2.4);
      s.head_hz = 15.0;
      s.raw_noise_deg = 4.0;
      s.raw_outlier_rate = 0.05;
      s.seed = seed;
      return s.Evidence(o);
    };
    sacc += quick(EvidenceOptions{}).saccade_share / 5;
    sacc_plain += quick(plain).saccade_share / 5;
  }
  EXPECT_GT(sacc, 0.5);  // passes the saccade mark (0.4) with room
  EXPECT_LT(sacc_plain, sacc - 0.08);
}

TEST(EngagementTest, StareIntoAnEmptyDirectionIsARest) {
  Scene s;
  s.duration = 10.0;
  s.objects.push_back({1, ObjectClass::kPedestrian, [](double) { return Vec2{10.0, -3.0}; }});
  s.yaw_deg = [](double) { return 30.0; };  // nothing there
  const CaseEvidence ev = s.Evidence();
  EXPECT_EQ(ev.engaged_share, 0.0);
  EXPECT_GT(ev.rest_share, 0.95);
  EXPECT_GT(ev.nothing_share, 0.95);
  EXPECT_EQ(ev.shift_rate_per_min, 0.0);
  EXPECT_GT(ev.still_off_share, 0.95);
  EXPECT_EQ(ev.limiting, "stares");
  EXPECT_LT(ev.attention_score, 0.5);
}

TEST(EngagementTest, FixedStarePastDenseParkedCarsIsNotEngagement) {
  Scene s;
  s.speed = 6.0;
  s.duration = 12.0;
  // Parked cars every 6 m along the left kerb; the head stares 25 deg left all the time.
  for (int k = 0; k < 16; ++k) {
    const double x = 8.0 + 6.0 * k;
    s.objects.push_back({100 + k, ObjectClass::kVehicle, [x](double) { return Vec2{x, 5.5}; }});
  }
  s.yaw_deg = [](double) { return 25.0; };
  const CaseEvidence ev = s.Evidence();
  size_t in_zones = 0;
  for (const auto& o : ev.objects) in_zones += (o.fv_s + o.pv_s) > 0 ? 1 : 0;
  EXPECT_GT(in_zones, 5u);            // the paper's metric counts them as observed
  EXPECT_LT(ev.engaged_share, 0.05);  // the head never follows one as it passes
  EXPECT_GT(ev.incidental_share, 0.3);
  EXPECT_GT(ev.rest_share, 0.6);
  EXPECT_GT(ev.still_off_share, 0.9);
  EXPECT_LT(ev.attention_score, 0.5);
}

TEST(EngagementTest, FollowingACrossingCarIsEngagementAStillHeadIsNot) {
  auto scene = [](bool follow) {
    Scene s;
    s.duration = 4.0;
    auto pos = [](double t) { return Vec2{10.0, -6.0 + 4.0 * t}; };  // crossing right to left
    s.objects.push_back({5, ObjectClass::kVehicle, pos});
    s.yaw_deg = [pos, follow](double t) { return follow ? BearingDeg(pos(t)) : 25.0; };
    return s.Evidence();
  };
  const CaseEvidence follow = scene(true), still = scene(false);
  EXPECT_GT(follow.engaged_share, 0.55);   // off the road ahead for most of its crossing
  EXPECT_GT(still.incidental_share, 0.1);  // it swept through the still head's view
  EXPECT_EQ(still.engaged_share, 0.0);
}

TEST(EngagementTest, HeadTurningLessThanTheGazeStillOnTheRoadUser) {
  // A pedestrian at a bearing of 40 deg; the head turns 0.8 of the way (the eyes do the rest).
  auto scene = [](const EvidenceOptions& o) {
    Scene s;
    s.duration = 6.0;
    const Vec2 p{9.0, 7.55};
    s.objects.push_back({3, ObjectClass::kPedestrian, [p](double) { return p; }});
    s.yaw_deg = [p](double t) { return std::fmod(t, 2.0) < 1.0 ? 0.0 : 0.8 * BearingDeg(p); };
    return s.Evidence(o);
  };
  EvidenceOptions strict;
  strict.gain_slack = 0.0;
  EXPECT_GT(scene({}).engaged_share, 0.4);
  EXPECT_EQ(scene(strict).engaged_share, 0.0);  // the paper's fixed 5 deg would miss it
}

TEST(EngagementTest, StaringAtTheLeadCarIsTheRoadAhead) {
  Scene s;
  s.speed = 8.0;
  s.duration = 10.0;
  s.objects.push_back({7, ObjectClass::kVehicle, [](double t) {
                         return Vec2{15.0 + 8.0 * t, 0.0};
                       }});
  s.yaw_deg = [](double) { return 0.0; };
  const CaseEvidence ev = s.Evidence();
  EXPECT_EQ(ev.engaged_share, 0.0);
  EXPECT_GT(ev.ahead_share, 0.95);
  EXPECT_GT(ev.forward_hold_share, 0.9);
  EXPECT_EQ(ev.shift_rate_per_min, 0.0);
  EXPECT_TRUE(ev.limiting == "scanning" || ev.limiting == "forward") << ev.limiting;
  EXPECT_LT(ev.attention_score, 0.5);
}

TEST(EngagementTest, BothWaysOnlyWhenTrafficCrossesFromBothSides) {
  // A pedestrian crossing from the left, looked at in turn with the road ahead; on the right
  // either a car crossing toward the path (never looked at) or one driving along the road.
  auto scene = [](int right) {  // 0 nothing, 1 crossing, 2 along the road
    Scene s;
    s.duration = 10.0;
    auto walker = [](double t) { return Vec2{12.0, 14.0 - 1.2 * t}; };
    s.objects.push_back({1, ObjectClass::kPedestrian, walker});
    if (right == 1) {
      s.objects.push_back({2, ObjectClass::kVehicle, [](double t) {
                             return Vec2{20.0, -16.0 + 1.2 * t};
                           }});
    } else if (right == 2) {
      s.objects.push_back({2, ObjectClass::kVehicle, [](double t) {
                             return Vec2{20.0 - 3.0 * t, -6.0};
                           }});
    }
    s.yaw_deg = [walker](double t) {
      return std::fmod(t, 2.0) < 1.0 ? 0.0 : BearingDeg(walker(t));
    };
    return s;
  };
  const CaseEvidence one = scene(0).Evidence(), both = scene(1).Evidence(),
                     along = scene(2).Evidence();
  EXPECT_FALSE(one.both_sides_demanded);
  EXPECT_GE(one.attention_score, 0.5) << one.limiting;  // one-sided, but nothing on the other
  EXPECT_FALSE(along.both_sides_demanded);              // traffic along the road: no demand
  EXPECT_GE(along.attention_score, 0.5) << along.limiting;
  EXPECT_GT(along.present_right_share, 0.5);  // though there was something to see
  EXPECT_TRUE(both.both_sides_demanded);
  EXPECT_EQ(both.engaged_right_share, 0.0);
  EXPECT_GT(both.engaged_left_share, 0.2);
  EXPECT_EQ(both.limiting, "both_ways");
  EXPECT_LT(both.attention_score, 0.5);
  EvidenceOptions moving;  // the previous rule: any moving road user demands its side
  moving.side_demand_crossing = false;
  EXPECT_TRUE(scene(2).Evidence(moving).both_sides_demanded);
}

TEST(EngagementTest, FollowingTheRoadIntoATurnIsNotALookToThatSide) {
  // The ego turns left on a 10 m radius; the head follows the road 15 m ahead, onto the car in
  // front there. Looking where the car is going is the road ahead, not a look to the left.
  auto scene = [] {
    Scene s;
    s.speed = 5.0;
    s.turn_rate_dps = RadToDeg(0.5);  // radius 10 m
    s.duration = 4.0;
    const Scene ref = s;
    // The point 15 m further along the arc from where the ego is at time t.
    auto ahead = [ref](double t) {
      const EgoPose e = ref.EgoAtTime(t + 15.0 / ref.speed);
      return Vec2{e.x_m, e.y_m};
    };
    s.objects.push_back({3, ObjectClass::kVehicle, ahead});
    s.yaw_deg = [ref, ahead](double t) {
      const EgoPose e = ref.EgoAtTime(t);
      const Vec2 p = ahead(t);
      return RadToDeg(WrapRad(std::atan2(p.y - e.y_m, p.x - e.x_m) - e.heading_rad));
    };
    return s;
  };
  const CaseEvidence now = scene().Evidence();
  EXPECT_EQ(now.engaged_left_share, 0.0);
  EXPECT_GT(now.ahead_share, 0.9);
  EvidenceOptions point;  // the road ahead as the one point 12 m on, sides by the car's axis
  point.path_ahead_far_m = point.path_ahead_m;
  point.side_beyond_path = false;
  const CaseEvidence before = scene().Evidence(point);
  EXPECT_GT(before.engaged_left_share, 0.3);  // the old rule credited a look to the left
}

TEST(EngagementTest, AGlanceCountsForTheSideItWentTo) {
  // Waiting at a crossing, the head follows a pedestrian who comes from the right (27 deg) and
  // walks across to the left: one glance, to the right-hand side's traffic. (In a turn the ego's
  // own rotation sweeps road users across the axis the same way.)
  Scene s;
  s.duration = 5.0;
  auto walker = [](double t) { return Vec2{8.0, -4.0 + 1.4 * t}; };
  s.objects.push_back({5, ObjectClass::kPedestrian, walker});
  s.yaw_deg = [walker](double t) { return BearingDeg(walker(t)); };
  const CaseEvidence ev = s.Evidence();
  EXPECT_GT(ev.engaged_right_share, 0.5);
  EXPECT_EQ(ev.engaged_left_share, 0.0);
}

TEST(EngagementTest, TheRoadAheadEndsWhereTheEgoJumps) {
  // The ego drives 50 m along x, then reappears 100 m away heading along y (a new lap's start,
  // as a simulator or a cut recording gives). The road ahead near the end of the first part is
  // unknown (straight on), not the bearing of the far-away restart.
  std::vector<EgoPose> ego;
  for (double t = 0; t <= 5.0 + 1e-9; t += 0.1) ego.push_back({t, 10.0 * t, 0.0, 0.0, 10.0});
  for (double t = 5.1; t <= 10.0 + 1e-9; t += 0.1) {
    ego.push_back({t, -100.0, 50.0 + 10.0 * (t - 5.1), kPi / 2, 10.0});
  }
  ConditionedHead head;
  for (double t = 0; t <= 10.0 + 1e-9; t += 1.0 / 30.0) {
    head.t.push_back(t);
    head.yaw_rad.push_back(0.0);
  }
  const HeadContext ctx({}, head.t, head, ego, EvidenceOptions{});
  double worst = 0.0;
  for (const double r : ctx.rel_yaw()) worst = std::max(worst, std::abs(RadToDeg(r)));
  EXPECT_LT(worst, 0.5);
}

TEST(EvidenceTest, OptionsValidate) {
  EvidenceOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.incidental_weight = 2;
  EXPECT_NE(o.Validate().find("incidental_weight"), std::string::npos);
  EvidenceOptions e;
  e.shift_rate_scale = 0;
  EXPECT_NE(e.Validate().find("engagement scales"), std::string::npos);
  e = {};
  e.ahead_deg = -1;
  EXPECT_NE(e.Validate().find("engagement angles"), std::string::npos);
}

}  // namespace
}  // namespace heed::attention
