#include "heed/attention/fixations.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

struct P {
  double x, y;
};

// A hand-built scene: the ego (eye at the origin of the vehicle frame) drives along the map x
// axis at `speed`; road users at map positions pos(t), seen at 10 Hz; the head at `hz` follows
// gain * gaze(t - lag) + bias, with white noise, where gaze(t) is given in degrees.
struct Built {
  double speed = 0, duration = 6, hz = 30, gain = 1, lag = 0, bias = 0, noise = 0;
  unsigned seed = 3;
  std::function<double(double)> gaze;  // deg
  struct User {
    int64_t id;
    bool moving;
    std::function<P(double)> pos;
  };
  std::vector<User> users;

  double BearingDeg(const User& u, double t) const {
    const P p = u.pos(t);
    return RadToDeg(std::atan2(p.y, p.x - speed * t));
  }
  Scene Make() const {
    Scene s;
    std::mt19937 rng(seed);
    std::normal_distribution<double> n01(0, 1);
    for (double t = 0; t <= duration + 1e-9; t += 1.0 / hz) {
      s.head.t.push_back(t);
      s.head.yaw_rad.push_back(DegToRad(gain * gaze(t - lag) + bias + noise * n01(rng)));
      s.head.ahead_lo_rad.push_back(0);
      s.head.ahead_hi_rad.push_back(0);
      s.head.down.push_back(0);
    }
    s.head.noise_deg = noise;
    for (const User& u : users) {
      SceneTrack tr;
      tr.id = u.id;
      tr.moving = u.moving;
      for (double t = 0; t <= duration + 1e-9; t += 0.1) {
        const P p = u.pos(t);
        const double d = std::hypot(p.x - speed * t, p.y);
        tr.t.push_back(t);
        tr.bearing_rad.push_back(DegToRad(BearingDeg(u, t)));
        tr.half_width_rad.push_back(std::atan(0.3 / d));  // a pedestrian-sized target
      }
      s.tracks.push_back(std::move(tr));
    }
    s.fixations = SegmentFixations(s.head, FixationOptions{});
    return s;
  }
};

// The gaze jumps (in 0.1 s) between the segments' directions: fn(t) per segment [t0, t1).
std::function<double(double)> Segments(
    std::vector<std::pair<double, std::function<double(double)>>> segs) {
  return [segs](double t) {
    for (size_t k = 0; k < segs.size(); ++k) {
      const double t0 = segs[k].first;
      const double t1 = k + 1 < segs.size() ? segs[k + 1].first : 1e9;
      if (t >= t1) continue;
      if (k > 0 && t < t0 + 0.1) {  // the saccade
        const double u = (t - t0) / 0.1;
        return (1 - u) * segs[k - 1].second(t0) + u * segs[k].second(t0 + 0.1);
      }
      return segs[k].second(t);
    }
    return segs.front().second(t);
  };
}

const Fixation* Longest(const std::vector<Fixation>& f, Content c) {
  const Fixation* best = nullptr;
  for (const auto& x : f) {
    if (x.content == c && (!best || x.t1 - x.t0 > best->t1 - best->t0)) best = &x;
  }
  return best;
}

TEST(FixationsTest, PursuitOfACrossingPedestrian) {
  Built b;
  b.speed = 0;  // waiting at the line; a pedestrian crosses 8 m ahead, right to left
  b.noise = 0.3;
  Built::User ped{7, true, [](double t) { return P{8.0, -4.0 + 1.4 * t}; }};
  b.users = {ped};
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1, [&b, ped](double t) { return b.BearingDeg(ped, t); }},
                     {4, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const Fixation* f = Longest(s.fixations, Content::kPursuit);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->track, 7);
  EXPECT_GT(f->t1 - f->t0, 2.5);
  const ContentEvidence e = SummariseFixations(s.fixations);
  EXPECT_GT(e.pursuit_share, 0.4);
  EXPECT_EQ(e.users_looked, 1u);
  EXPECT_EQ(e.nothing_looks, 0u);
}

TEST(FixationsTest, StillLookAtAParkedCar) {
  Built b;
  b.speed = 0;  // stopped: the parked car's bearing does not move
  b.noise = 0.3;
  Built::User car{3, false, [](double) { return P{12.0, 5.0}; }};
  b.users = {car};
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1.5, [&b, car](double t) { return b.BearingDeg(car, t); }},
                     {4, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const Fixation* f = Longest(s.fixations, Content::kStillUser);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->track, 3);
  EXPECT_EQ(Longest(s.fixations, Content::kNothing), nullptr);
  EXPECT_GT(SummariseFixations(s.fixations).still_user_share, 0.3);
}

TEST(FixationsTest, LookAtNothing) {
  Built b;
  b.speed = 8;
  b.noise = 0.3;
  // A pedestrian walks on the other side; the head holds 30 deg left where nothing is.
  b.users = {{5, true, [](double t) { return P{30.0, -6.0 + 0.2 * t}; }}};
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1, [](double) { return 30.0; }},
                     {2.5, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const Fixation* f = Longest(s.fixations, Content::kNothing);
  ASSERT_NE(f, nullptr);
  EXPECT_TRUE(f->off_axis);
  EXPECT_NEAR(f->t1 - f->t0, 1.3, 0.25);
  const ContentEvidence e = SummariseFixations(s.fixations);
  EXPECT_EQ(e.nothing_looks, 1u);
  EXPECT_EQ(e.users_looked, 0u);
  EXPECT_DOUBLE_EQ(e.user_share(), 0.0);
}

TEST(FixationsTest, MirrorGlanceIsOneShortLookAtNothingBetweenLooksAhead) {
  Built b;
  b.speed = 10;
  b.noise = 0.3;
  b.users = {{1, true, [](double t) { return P{40.0 + 12.0 * t, 3.5}; }}};  // overtaking lane
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {2, [](double) { return -50.0; }},  // the right mirror, 0.5 s
                     {2.5, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  ASSERT_EQ(s.fixations.size(), 3u);
  EXPECT_EQ(s.fixations[0].content, Content::kAhead);
  EXPECT_EQ(s.fixations[1].content, Content::kNothing);
  EXPECT_TRUE(s.fixations[1].off_axis);
  EXPECT_NEAR(s.fixations[1].t1 - s.fixations[1].t0, 0.3, 0.15);
  EXPECT_EQ(s.fixations[2].content, Content::kAhead);
}

TEST(FixationsTest, StarePastARowOfParkedCarsIsALookAtNothing) {
  Built b;
  b.speed = 10;
  b.noise = 0.3;
  b.duration = 7;
  // Parked cars every 6 m on the left kerb: each sweeps through the stare direction.
  for (int k = 0; k < 14; ++k) {
    b.users.push_back({100 + k, false, [k](double) { return P{10.0 + 6.0 * k, 4.0}; }});
  }
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1, [](double) { return 20.0; }},
                     {5, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const ContentEvidence e = SummariseFixations(s.fixations);
  const Fixation* f = Longest(s.fixations, Content::kNothing);
  ASSERT_NE(f, nullptr);
  EXPECT_GT(f->t1 - f->t0, 3.5);
  EXPECT_LT(e.user_share(), 0.05);
  EXPECT_EQ(e.users_looked, 0u);
}

TEST(FixationsTest, KnownGainAndLagAreRecovered) {
  for (const auto& [gain, lag] : {std::pair{0.75, 0.2}, std::pair{0.9, 0.05}, {0.65, 0.28}}) {
    Built b;
    b.speed = 6;
    b.noise = 0.5;
    b.duration = 24;
    b.gain = gain;
    b.lag = lag;
    // Road users crossing both ways and a car passing; the gaze pursues each in turn.
    b.users = {{1, true, [](double t) { return P{14.0 + 6 * t, -6.0 + 1.5 * t}; }},
               {2, true, [](double t) { return P{12.0 + 6 * t, 8.0 - 1.5 * (t - 6)}; }},
               {3, true, [](double t) { return P{45.0 + 6 * t - 8 * (t - 12), 9.0}; }},
               {4, true, [](double t) { return P{15.0 + 6 * t, -10.0 + 1.3 * (t - 18)}; }}};
    const auto& u = b.users;
    b.gaze = Segments({{0, [&](double t) { return b.BearingDeg(u[0], t); }},
                       {4, [](double) { return 0.0; }},
                       {6, [&](double t) { return b.BearingDeg(u[1], t); }},
                       {10, [](double) { return 0.0; }},
                       {12, [&](double t) { return b.BearingDeg(u[2], t); }},
                       {16, [](double) { return 0.0; }},
                       {18, [&](double t) { return b.BearingDeg(u[3], t); }}});
    const Scene s = b.Make();
    const HeadCalibration c = CalibrateHead({s}, FixationOptions{});
    EXPECT_NEAR(c.gain, gain, 0.05) << gain << " " << lag;
    EXPECT_NEAR(c.lag_s, lag, 0.05) << gain << " " << lag;
    EXPECT_GT(c.support_s, 4.0);
    // With the calibration the pursuits are explained; with gain 1 and lag 0 they are not all.
    Scene with = s, without = s;
    ExplainFixations(with.head, with.tracks, c, FixationOptions{}, &with.fixations);
    ExplainFixations(without.head, without.tracks, HeadCalibration{}, FixationOptions{},
                     &without.fixations);
    EXPECT_GT(SummariseFixations(with.fixations).user_share(),
              SummariseFixations(without.fixations).user_share() + 0.1)
        << gain << " " << lag;
  }
}

TEST(FixationsTest, SlowDriftAfterATargetIsNotAPursuit) {
  Built b;
  b.speed = 0;
  b.noise = 0.3;
  Built::User ped{9, true, [](double t) { return P{10.0, -3.0 + 1.2 * t}; }};
  b.users = {ped};
  // The head creeps after the pedestrian with a 1.5 s time constant, never saccading.
  b.gaze = [&b, ped](double t) {
    double h = 0;
    for (double q = 0; q < t; q += 0.01) h += (b.BearingDeg(ped, q) - h) * 0.01 / 1.5;
    return h;
  };
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const ContentEvidence e = SummariseFixations(s.fixations);
  EXPECT_LT(e.pursuit_share, 0.2);
}

TEST(FixationsTest, OneSidedDriverLooksLeftOnlyWithTrafficOnBothSides) {
  Built b;
  b.speed = 0;  // waiting at the give-way line
  b.noise = 0.3;
  b.duration = 8;
  // A car approaches from the left, another from the right; the driver follows the left one
  // twice and never turns right.
  Built::User left{1, true, [](double t) { return P{10.0, 30.0 - 2.0 * t}; }};
  Built::User right{2, true, [](double t) { return P{10.0, -30.0 + 2.0 * t}; }};
  b.users = {left, right};
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1, [&b, left](double t) { return b.BearingDeg(left, t); }},
                     {3, [](double) { return 0.0; }},
                     {4.5, [&b, left](double t) { return b.BearingDeg(left, t); }},
                     {6.5, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const ContentEvidence e = SummariseFixations(s.fixations);
  EXPECT_GT(e.look_left_s, 3.0);
  EXPECT_DOUBLE_EQ(e.look_right_s, 0.0);
  EXPECT_GT(e.demand_left_s, 6.0);
  EXPECT_GT(e.demand_right_s, 6.0);
  EXPECT_GT(e.moving_user_share, 0.4);
  EXPECT_LT(SideCoverage(e), 0.05);
  // The same driver turning to the right car too covers both sides.
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1, [&b, left](double t) { return b.BearingDeg(left, t); }},
                     {3, [](double) { return 0.0; }},
                     {4.5, [&b, right](double t) { return b.BearingDeg(right, t); }},
                     {6.5, [](double) { return 0.0; }}});
  Scene both = b.Make();
  ExplainFixations(both.head, both.tracks, HeadCalibration{}, FixationOptions{}, &both.fixations);
  const ContentEvidence eb = SummariseFixations(both.fixations);
  EXPECT_GT(eb.look_right_s, 1.5);
  EXPECT_GT(SideCoverage(eb), 0.3);
}

TEST(FixationsTest, StareAtAParkedCarIsAStaticLookNotAMovingOne) {
  Built b;
  b.speed = 0;
  b.noise = 0.3;
  b.duration = 8;
  Built::User car{3, false, [](double) { return P{12.0, 5.0}; }};
  Built::User ped{4, true, [](double t) { return P{9.0, -5.0 + 1.2 * t}; }};
  b.users = {car, ped};
  b.gaze = Segments({{0, [](double) { return 0.0; }},
                     {1, [&b, car](double t) { return b.BearingDeg(car, t); }},
                     {7, [](double) { return 0.0; }}});
  Scene s = b.Make();
  ExplainFixations(s.head, s.tracks, HeadCalibration{}, FixationOptions{}, &s.fixations);
  const ContentEvidence e = SummariseFixations(s.fixations);
  EXPECT_GT(e.static_user_share, 0.6);
  EXPECT_DOUBLE_EQ(e.moving_user_share, 0.0);
  EXPECT_NEAR(e.user_share(), e.static_user_share + e.moving_user_share, 1e-12);
}

TEST(FixationsTest, OptionsValidate) {
  EXPECT_EQ(FixationOptions{}.Validate(), "");
  FixationOptions o;
  o.gain_step = 0;
  EXPECT_NE(o.Validate(), "");
  o = {};
  o.user_cover = 1.5;
  EXPECT_NE(o.Validate(), "");
}

}  // namespace
}  // namespace heed::attention
