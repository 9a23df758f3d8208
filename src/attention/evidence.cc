#include "heed/attention/evidence.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

EgoPose EgoAt(const std::vector<EgoPose>& ego, double t) { return InterpolateEgo(ego, t); }

Vec2 ToMap(const EgoPose& e, double x, double y) { return MapFromVehicle(e, {x, y}); }

double MedianOf(std::vector<double> v, double fallback) {
  if (v.empty()) return fallback;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The conditioned yaw's measurement noise, deg: the robust spread (1.4826 MAD) of its second
// differences over samples at most 0.1 s apart, which are near zero for fixations, pursuits and
// slow drifts alike and large only at a saccade's two ends, divided by sqrt(6) (the spread of
// the second difference of white noise of sd 1). 0 with fewer than 20 such samples.
double YawNoiseDeg(const std::vector<double>& t, const std::vector<double>& yaw_rad) {
  std::vector<double> d2;
  d2.reserve(t.size());
  for (size_t i = 1; i + 1 < t.size(); ++i) {
    if (t[i + 1] - t[i] > 0.1 || t[i] - t[i - 1] > 0.1) continue;
    d2.push_back(RadToDeg(yaw_rad[i + 1] - 2 * yaw_rad[i] + yaw_rad[i - 1]));
  }
  if (d2.size() < 20) return 0.0;
  const double med = MedianOf(d2, 0.0);
  for (double& v : d2) v = std::abs(v - med);
  return 1.4826 * MedianOf(std::move(d2), 0.0) / std::sqrt(6.0);
}

// The yaw range a hold (forward or still) may span, rad: hold_range_deg, or hold_noise_k noise
// sds of a noisy head.
double HoldRangeRad(const EvidenceOptions& o, double noise_deg) {
  return DegToRad(std::max(o.hold_range_deg, o.hold_noise_k * noise_deg));
}

// Total length of the parts of sorted, disjoint intervals inside [t0, t1].
double Overlap(const std::vector<std::pair<double, double>>& iv, double t0, double t1) {
  double s = 0.0;
  for (const auto& [a, b] : iv) {
    const double lo = std::max(a, t0), hi = std::min(b, t1);
    if (hi > lo) s += hi - lo;
  }
  return s;
}

constexpr double kMaxStepM = 5.0;      // ego samples farther apart than this and ...
constexpr double kMaxSpeedMps = 60.0;  // ... than this speed allows are not one path

// The road ahead at each ego sample: the bearing, in the vehicle frame, of the ego position
// `near_m` further along the driven path, and the span [lo, hi] of the bearings of the positions
// between `near_m` and `far_m` on (sampled every 2 m; all 0 when the drive ends before
// near_m / 2).
struct RoadAhead {
  double near = 0.0, lo = 0.0, hi = 0.0;
};
std::vector<RoadAhead> PathAheadSpan(const std::vector<EgoPose>& ego, double near_m, double far_m) {
  const size_t n = ego.size();
  std::vector<double> cum(n, 0.0);
  std::vector<size_t> seg(n, 0);  // a jump no vehicle makes (a new lap's start) ends the path
  for (size_t i = 1; i < n; ++i) {
    const double step = std::hypot(ego[i].x_m - ego[i - 1].x_m, ego[i].y_m - ego[i - 1].y_m);
    const bool jump = step > std::max(kMaxStepM, kMaxSpeedMps * (ego[i].t - ego[i - 1].t));
    seg[i] = seg[i - 1] + (jump ? 1 : 0);
    cum[i] = cum[i - 1] + (jump ? 0.0 : step);
  }
  std::vector<double> dist{near_m};
  for (double d = near_m + 2.0; d < far_m + 1e-9; d += 2.0) dist.push_back(d);
  std::vector<size_t> j(dist.size(), 0);
  std::vector<RoadAhead> out(n);
  for (size_t i = 0; i < n; ++i) {
    bool any = false;
    for (size_t k = 0; k < dist.size(); ++k) {
      j[k] = std::max(j[k], i);
      while (j[k] + 1 < n && seg[j[k] + 1] == seg[i] && cum[j[k]] - cum[i] < dist[k]) ++j[k];
      if (cum[j[k]] - cum[i] < (k == 0 ? 0.5 * near_m : dist[k])) continue;  // drive ends
      const double dx = ego[j[k]].x_m - ego[i].x_m, dy = ego[j[k]].y_m - ego[i].y_m;
      const double a = AngleDiffRad(std::atan2(dy, dx), ego[i].heading_rad);
      if (k == 0) out[i].near = a;
      out[i].lo = any ? std::min(out[i].lo, a) : a;
      out[i].hi = any ? std::max(out[i].hi, a) : a;
      any = true;
    }
  }
  return out;
}

// Least-squares slope of y over x (0 with fewer than 2 points or no spread).
double Slope(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  if (n < 2) return 0.0;
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  return sxx > 1e-12 ? sxy / sxx : 0.0;
}

// A road user as the head sees it: bearing and angular half-width from the eye, per detection.
struct Sighting {
  double t, bearing, half_width;
  bool in_roi;
};
struct UserTrack {
  int64_t id = -1;
  std::vector<Sighting> dets;  // time order
  int side = 0;
  bool moving = false;
  bool crossing = false;  // moving across the ego's heading (lateral speed >= moving_speed_mps)
  bool in_roi = false;    // seen in the ROI at least once
};

// The confirmed road users of a case, wherever they are in front of the car (not only in the
// ROI): a driver looking at a car 30 m away looks at something. The eye point is recovered from
// the ROI detections (their bearing and distance are measured from it).
std::vector<UserTrack> UsersOf(const std::vector<DetectionGaze>& detections,
                               const std::vector<EgoPose>& ego, const EvidenceOptions& o) {
  Vec2 eye{0, 0};
  for (const DetectionGaze& d : detections) {
    if (!d.in_roi) continue;
    eye = {d.x_m - d.angles.distance_m * std::cos(d.angles.bearing_rad),
           d.y_m - d.angles.distance_m * std::sin(d.angles.bearing_rad)};
    break;
  }
  std::map<int64_t, std::vector<const DetectionGaze*>> by_id;
  for (const DetectionGaze& d : detections) {
    if (d.id >= 0 && d.cls != ObjectClass::kUnknown && d.x_m > 0) by_id[d.id].push_back(&d);
  }
  std::vector<UserTrack> out;
  for (const auto& [id, dets] : by_id) {
    if (dets.size() < static_cast<size_t>(o.min_track_detections)) continue;
    if (dets.back()->t - dets.front()->t < o.min_track_span_s) continue;
    UserTrack u;
    u.id = id;
    double mean_y = 0;
    for (const DetectionGaze* d : dets) {
      Sighting s{d->t, d->angles.bearing_rad, d->angles.half_width_rad, d->in_roi};
      if (!d->in_roi) {
        const double dx = d->x_m - eye.x, dy = d->y_m - eye.y, dist = std::hypot(dx, dy);
        const double r = d->cls == ObjectClass::kVehicle
                             ? 1.0
                             : (d->cls == ObjectClass::kCyclist ? 0.6 : 0.3);  // M5 defaults
        s.bearing = std::atan2(dy, dx);
        s.half_width = dist > r ? std::atan(r / dist) : kPi / 2;
      }
      u.in_roi = u.in_roi || d->in_roi;
      mean_y += d->y_m;
      u.dets.push_back(s);
    }
    u.side = mean_y >= 0 ? 1 : -1;
    const EgoPose e0 = EgoAt(ego, dets.front()->t), e1 = EgoAt(ego, dets.back()->t);
    const Vec2 p0 = ToMap(e0, dets.front()->x_m, dets.front()->y_m);
    const Vec2 p1 = ToMap(e1, dets.back()->x_m, dets.back()->y_m);
    const double span = dets.back()->t - dets.front()->t;
    u.moving = std::hypot(p1.x - p0.x, p1.y - p0.y) / span >= o.moving_speed_mps;
    const EgoPose mid = EgoAt(ego, 0.5 * (dets.front()->t + dets.back()->t));
    const double lateral_m = VehicleFromMap(mid, p1).y - VehicleFromMap(mid, p0).y;
    u.crossing = std::abs(lateral_m) / span >= o.moving_speed_mps;
    out.push_back(std::move(u));
  }
  return out;
}

// The side of the car a look at `angle` counts for at head sample `i` (+1 left, -1 right, 0
// none): more than `margin` beyond the car's axis, and with side_beyond_path also beyond the road
// ahead's span.
int SideOf(double angle, const HeadContext& hc, size_t i, double margin, const EvidenceOptions& o) {
  const double left = o.side_beyond_path ? std::max(0.0, hc.ahead_hi()[i]) : 0.0;
  const double right = o.side_beyond_path ? std::min(0.0, hc.ahead_lo()[i]) : 0.0;
  if (angle > left + margin) return 1;
  if (angle < right - margin) return -1;
  return 0;
}

// What the head rests on, sample by sample: a road user it looks at (and follows when the road
// user moves across the view), the road ahead, or nothing. Fills the engagement fields of `ev`.
void ComputeEngagement(const std::vector<UserTrack>& users, const HeadContext& hc, double t0,
                       double t1, const EvidenceOptions& o, CaseEvidence* ev) {
  const ConditionedHead& head = hc.head();
  const auto& t = head.t;
  const size_t b = static_cast<size_t>(std::lower_bound(t.begin(), t.end(), t0) - t.begin());
  const size_t e = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), t1) - t.begin());
  if (e < b + 3) return;
  const size_t n = e - b;
  std::vector<double> dt(n);
  for (size_t i = 0; i < n; ++i) {
    dt[i] = i + 1 < n ? std::min(t[b + i + 1] - t[b + i], 0.2) : dt[i - 1];
  }
  enum : uint8_t { kNothing = 0, kAhead = 1, kEngaged = 2, kDown = 3 };
  std::vector<uint8_t> cat(n, kNothing);
  std::vector<uint8_t> incidental(n, 0), available(n, 0), ahead_user(n, 0);
  std::vector<int8_t> engaged_side(n, 0);
  std::vector<uint8_t> present(n, 0);  // bit 0: a road user beyond the road ahead left, 1: right
  std::vector<uint8_t> roi_engaged(n, 0), pursuit(n, 0);
  const double ahead = DegToRad(o.ahead_deg);
  const double on0 = DegToRad(o.on_user_deg);
  double side_presence[2] = {0, 0};
  for (const UserTrack& u : users) {
    const auto& d = u.dets;
    // Time in view on each side of the car (by its bearing at the time) of the road users that
    // demand both sides be checked.
    if (o.side_demand_crossing ? u.crossing : u.moving) {
      for (size_t q = 0; q + 1 < d.size(); ++q) {
        side_presence[d[q].bearing >= 0 ? 0 : 1] += std::min(d[q + 1].t - d[q].t, 0.5);
      }
    }
    ++ev->users_present;
    // Per head sample in the track's time span: on it or not (nearest detection in time).
    size_t k = 0;
    std::vector<int> on(n, 0);  // 0 not on, 1 on
    std::vector<double> bear(n, 0.0);
    std::vector<uint8_t> roi(n, 0);
    for (size_t i = 0; i < n; ++i) {
      const double ti = t[b + i];
      if (ti < d.front().t - o.frame_max_age_s || ti > d.back().t + o.frame_max_age_s) continue;
      while (k + 1 < d.size() && std::abs(d[k + 1].t - ti) <= std::abs(d[k].t - ti)) ++k;
      if (std::abs(d[k].t - ti) > o.frame_max_age_s) continue;
      const double br = d[k].bearing;
      const double th = head.yaw_rad[b + i];
      const bool user_ahead = std::abs(hc.OffRoadAhead(b + i, br)) <= ahead;
      if (!user_ahead) {
        const int side = SideOf(br, hc, b + i, 0.0, o);
        if (side != 0) present[i] |= side > 0 ? 1 : 2;
      }
      if (!user_ahead && d[k].in_roi) available[i] = 1;
      const double off = std::abs(WrapRad(br - th)) - d[k].half_width;
      if (off <= on0 + o.gain_slack * std::abs(br)) {
        on[i] = user_ahead ? 2 : 1;
        bear[i] = br;
        roi[i] = d[k].in_roi ? 1 : 0;
      }
    }
    // Runs of samples on this road user.
    bool glanced = false;
    for (size_t i = 0; i < n;) {
      if (!on[i]) {
        ++i;
        continue;
      }
      size_t j = i;
      int n_ahead = 0;
      while (j < n && on[j]) n_ahead += on[j++] == 2 ? 1 : 0;
      double dur = 0.0;
      for (size_t q = i; q < j; ++q) dur += dt[q];
      if (dur >= o.min_glance_s) {
        // Does the head follow the road user's bearing?
        std::vector<double> tx, by, hy;
        for (size_t q = i; q < j; ++q) {
          tx.push_back(t[b + q]);
          by.push_back(RadToDeg(bear[q]));
          hy.push_back(RadToDeg(head.yaw_rad[b + q]));
        }
        const double beta = Slope(tx, by), eta = Slope(tx, hy);
        const bool moving_across = std::abs(beta) >= o.follow_rate_deg_s;
        const bool followed = !moving_across || eta / beta >= o.follow_ratio;
        const bool is_ahead = 2 * n_ahead > static_cast<int>(j - i);
        double credit = moving_across ? dur : std::min(dur, o.static_glance_max_s);
        // The side the glance went to: where the road user was when it began (the ego's own
        // turn can sweep it across the axis while the head stays on it).
        const int start_side = SideOf(bear[i], hc, b + i, 0.0, o);
        for (size_t q = i; q < j; ++q) {
          if (!followed) {
            incidental[q] = 1;
            continue;
          }
          if (is_ahead) {
            ahead_user[q] = 1;
            continue;
          }
          if (moving_across) pursuit[q] = 1;
          if (credit <= 0) break;
          credit -= dt[q];
          cat[q] = kEngaged;
          engaged_side[q] = static_cast<int8_t>(start_side);
          roi_engaged[q] = roi_engaged[q] || roi[q];
        }
        if (followed && !is_ahead) glanced = true;
      }
      i = j;
    }
    if (glanced) ++ev->users_glanced;
  }
  // Categories, rests, side looks.
  double total = 0, engaged = 0, engaged_roi = 0, inc = 0, ah = 0, nothing = 0, rest = 0, avail = 0;
  double side_t[2] = {0, 0};
  size_t glances = 0;  // runs of engaged samples
  const double side_lim = DegToRad(o.side_look_deg);
  for (size_t i = 0; i < n; ++i) {
    if (hc.HeadDownAt(t[b + i])) {
      cat[i] = kDown;
    } else if (std::abs(hc.rel_yaw()[b + i]) <= ahead || (cat[i] != kEngaged && ahead_user[i])) {
      cat[i] = kAhead;  // the head on the road ahead, whatever lies near that direction
    }
  }
  double present_t[2] = {0, 0};
  for (size_t i = 0; i < n; ++i) {
    if (present[i] & 1) present_t[0] += dt[i];
    if (present[i] & 2) present_t[1] += dt[i];
  }
  for (size_t i = 0; i < n;) {
    size_t j = i;
    double dur = 0.0;
    while (j < n && cat[j] == cat[i]) dur += dt[j++];
    if (cat[i] == kEngaged) ++glances;
    for (size_t q = i; q < j; ++q) {
      total += dt[q];
      avail += available[q] ? dt[q] : 0.0;
      switch (cat[q]) {
        case kEngaged:
          engaged += dt[q];
          engaged_roi += roi_engaged[q] ? dt[q] : 0.0;
          if (engaged_side[q] != 0) side_t[engaged_side[q] > 0 ? 0 : 1] += dt[q];
          break;
        case kAhead:
          ah += dt[q];
          break;
        case kNothing: {
          nothing += dt[q];
          inc += incidental[q] ? dt[q] : 0.0;
          if (dur >= o.rest_s) {
            rest += dt[q];
          } else {
            const double y = head.yaw_rad[b + q];  // a short check to one side of the car
            const int side = SideOf(y, hc, b + q, side_lim, o);
            if (side != 0) side_t[side > 0 ? 0 : 1] += dt[q];
          }
          break;
        }
        default:
          break;
      }
    }
    i = j;
  }
  if (total <= 0) return;
  // Gaze shifts and still holds off the road ahead, on the yaw smoothed over +-smooth_s.
  std::vector<double> ys(n);
  {
    size_t lo = 0, hi = 0;
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
      while (hi < n && t[b + hi] <= t[b + i] + o.shift_smooth_s) sum += head.yaw_rad[b + hi++];
      while (t[b + lo] < t[b + i] - o.shift_smooth_s) sum -= head.yaw_rad[b + lo++];
      ys[i] = sum / static_cast<double>(hi - lo);
    }
  }
  // The head's measurement noise (deg, one sample): still holds and head travel are judged
  // above it, so that noise neither breaks a stare into pieces nor passes for slow travel.
  const double noise_deg = hc.yaw_noise_deg();
  ev->head_noise_deg = noise_deg;
  size_t shifts = 0;
  const double shift = DegToRad(o.shift_deg);
  for (size_t i = 0, j = 0; i < n;) {
    j = std::max(j, i + 1);
    while (j < n && t[b + j] < t[b + i] + o.shift_window_s) ++j;
    if (j >= n) break;
    if (t[b + j] - t[b + i] <= 2 * o.shift_window_s && std::abs(ys[j] - ys[i]) >= shift) {
      ++shifts;
      i = j;  // one shift counted once
    } else {
      ++i;
    }
  }
  double still = 0;
  const double range = HoldRangeRad(o, noise_deg);
  for (size_t i = 0; i < n;) {
    auto off = [&](size_t q) { return (cat[q] == kNothing || cat[q] == kEngaged) && !pursuit[q]; };
    if (!off(i)) {
      ++i;
      continue;
    }
    double lo = ys[i], hi = ys[i], dur = dt[i];
    size_t j = i + 1;
    while (j < n && off(j) && t[b + j] - t[b + j - 1] <= head.max_gap_s) {
      const double nlo = std::min(lo, ys[j]), nhi = std::max(hi, ys[j]);
      if (nhi - nlo > range) break;
      lo = nlo;
      hi = nhi;
      dur += dt[j++];
    }
    if (dur >= o.still_off_s) still += dur;
    i = j;
  }
  ev->shift_rate_per_min = static_cast<double>(shifts) / (total / 60.0);
  ev->still_off_share = still / total;
  ev->head_time_s = total;
  ev->engaged_share = engaged / total;
  ev->roi_engaged_share = engaged_roi / total;
  ev->incidental_share = inc / total;
  ev->ahead_share = ah / total;
  ev->nothing_share = nothing / total;
  ev->rest_share = rest / total;
  ev->available_share = avail / total;
  ev->glance_rate_per_min = static_cast<double>(glances) / (total / 60.0);
  // Saccades: how much of the head's yaw travel is fast. The yaw velocity over
  // +-saccade_window_s/2 (on the smoothed yaw); travel at >= travel_min_deg_s and at >=
  // travel_noise_k noise sds over that window (above the noise) not following a road user
  // counts, and the part of it at >= saccade_deg_s is saccadic. An engaged head jumps from one
  // thing to the next; a drowsy head drifts slowly after them.
  {
    const double hw = o.saccade_window_s / 2;
    const double travel_min =
        std::max(o.travel_min_deg_s, o.travel_noise_k * noise_deg / o.saccade_window_s);
    double travel = 0, fast = 0;
    for (size_t i = 0, lo = 0, hi = 0; i < n; ++i) {
      while (t[b + lo] < t[b + i] - hw) ++lo;
      while (hi + 1 < n && t[b + hi + 1] <= t[b + i] + hw) ++hi;
      if (pursuit[i] || cat[i] == kDown || hi <= lo || t[b + hi] - t[b + lo] <= hw) continue;
      const double v = std::abs(RadToDeg(ys[hi] - ys[lo])) / (t[b + hi] - t[b + lo]);
      if (v < travel_min) continue;
      travel += v * dt[i];
      if (v >= o.saccade_deg_s) fast += v * dt[i];
    }
    ev->saccade_share = travel > 0 ? fast / travel : 1.0;
  }
  ev->engaged_left_share = side_t[0] / total;
  ev->engaged_right_share = side_t[1] / total;
  ev->present_left_share = present_t[0] / total;
  ev->present_right_share = present_t[1] / total;
  ev->both_sides_demanded =
      side_presence[0] >= o.side_demand_s && side_presence[1] >= o.side_demand_s;
}

}  // namespace

Scene SceneOf(const std::vector<DetectionGaze>& detections, const std::vector<EgoPose>& ego,
              const HeadContext& hc, double t0, double t1, const EvidenceOptions& o) {
  Scene s;
  const ConditionedHead& head = hc.head();
  const auto& t = head.t;
  const size_t b = static_cast<size_t>(std::lower_bound(t.begin(), t.end(), t0) - t.begin());
  const size_t e = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), t1) - t.begin());
  for (size_t i = b; i < e; ++i) {
    s.head.t.push_back(t[i]);
    s.head.yaw_rad.push_back(head.yaw_rad[i]);
    s.head.ahead_lo_rad.push_back(hc.ahead_lo()[i]);
    s.head.ahead_hi_rad.push_back(hc.ahead_hi()[i]);
    s.head.down.push_back(hc.HeadDownAt(t[i]) ? 1 : 0);
  }
  s.head.noise_deg = hc.yaw_noise_deg();
  for (const UserTrack& u : UsersOf(detections, ego, o)) {
    SceneTrack tr;
    tr.id = u.id;
    tr.moving = u.moving;
    for (const Sighting& d : u.dets) {
      tr.t.push_back(d.t);
      tr.bearing_rad.push_back(d.bearing);
      tr.half_width_rad.push_back(d.half_width);
    }
    s.tracks.push_back(std::move(tr));
  }
  s.fixations = SegmentFixations(s.head, o.fixation);
  return s;
}

// The log of the share of fixation time on road users (a regular driver's share varies over a
// wide range, an inattentive one's is near 0: the log spreads the two apart evenly; a look at a
// road user that never moves counts static_weight), less twice the share on nothing,
// unexplained (a drifting head) or down, plus side_weight * log(side coverage + side_floor).
double ContentScore(const ContentEvidence& c, const EvidenceOptions& o) {
  if (c.fixation_s <= 0) return std::log(0.02) + o.side_weight * std::log(o.side_floor);
  return std::log(c.moving_user_share + o.static_weight * c.static_user_share + 0.02) -
         2.0 * (c.nothing_share + c.unexplained_share + c.down_share) +
         o.side_weight * std::log(SideCoverage(c, o.side_min_demand_s) + o.side_floor);
}

std::string EvidenceOptions::Validate() const {
  if (auto e = fixation.Validate(); !e.empty()) return "fixation: " + e;
  if (!(min_dwell_s > 0)) return "min_dwell_s must be > 0";
  if (!(pv_weight >= 0 && pv_weight <= 1)) return "pv_weight must be in [0, 1]";
  if (min_track_detections < 1) return "min_track_detections must be >= 1";
  if (!(incidental_weight >= 0 && incidental_weight <= 1)) {
    return "incidental_weight must be in [0, 1]";
  }
  if (!(hold_s > 0 && hold_range_deg > 0)) return "hold_s and hold_range_deg must be > 0";
  if (!(travel_noise_k >= 0 && hold_noise_k >= 0)) {
    return "travel_noise_k and hold_noise_k must be >= 0";
  }
  if (!(min_head_time_share >= 0 && min_head_time_share <= 1)) {
    return "min_head_time_share must be in [0, 1]";
  }
  if (!std::isnan(regular_threshold) && !std::isfinite(regular_threshold)) {
    return "regular_threshold must be finite";
  }
  if (!(content_scale > 0 && timing_scale > 0 && boundary_min <= boundary_max &&
        static_weight >= 0 && static_weight <= 1 && side_weight >= 0 && side_floor > 0 &&
        side_min_demand_s >= 0)) {
    return "the decision's scales must be > 0 and boundary_min <= boundary_max";
  }
  if (!(proximity_scale_m > 0)) return "proximity_scale_m must be > 0";
  if (!(head_down_scale > 0)) {
    return "the decision scales must be > 0";
  }
  if (!(shift_rate_scale > 0 && still_off_scale > 0 && engaged_hold_scale > 0 &&
        both_sides_engaged_scale > 0)) {
    return "the engagement scales must be > 0";
  }
  if (!(on_user_deg > 0 && gain_slack >= 0 && ahead_deg > 0 && rest_s > 0 && frame_max_age_s > 0 &&
        static_glance_max_s > 0 && follow_ratio >= 0 && saccade_window_s > 0 &&
        travel_min_deg_s > 0 && saccade_deg_s > travel_min_deg_s && saccade_scale > 0)) {
    return "the engagement angles and times must be > 0";
  }
  return {};
}

HeadContext::HeadContext(std::vector<double> down_t, std::vector<double> pitch_t,
                         const ConditionedHead& head, const std::vector<EgoPose>& ego,
                         const EvidenceOptions& o)
    : down_t_(std::move(down_t)),
      pitch_t_(std::move(pitch_t)),
      head_(&head),
      window_s_(o.head_down_window_s) {
  // Head yaw relative to the path ahead, sample by sample.
  // Inside the span of the road ahead it is 0; outside, the angle to its nearer end.
  const std::vector<RoadAhead> ahead = PathAheadSpan(ego, o.path_ahead_m, o.path_ahead_far_m);
  const size_t n = head.t.size();
  ahead_lo_.assign(n, 0.0);
  ahead_hi_.assign(n, 0.0);
  rel_yaw_.resize(n);
  rel_point_.resize(n);
  for (size_t i = 0, k = 0; i < n; ++i) {
    while (k + 1 < ego.size() && ego[k + 1].t <= head.t[i]) ++k;
    const RoadAhead r = ego.empty() ? RoadAhead{} : ahead[k];
    ahead_lo_[i] = r.lo;
    ahead_hi_[i] = r.hi;
    rel_yaw_[i] = OffRoadAhead(i, head.yaw_rad[i]);
    rel_point_[i] = WrapRad(head.yaw_rad[i] - r.near);
  }
  // Forward holds: maximal runs of conditioned samples without gaps whose yaw relative to the
  // path ahead stays within hold_range_deg (or hold_noise_k noise sds) and near 0, lasting at
  // least hold_s.
  const auto& t = head.t;
  const auto& y = rel_point_;
  noise_deg_ = YawNoiseDeg(head.t, head.yaw_rad);
  const double range = HoldRangeRad(o, noise_deg_);
  const double fwd = DegToRad(o.hold_forward_deg);
  size_t i = 0;
  while (i < t.size()) {
    if (std::abs(y[i]) > fwd) {
      ++i;
      continue;
    }
    double lo = y[i], hi = y[i];
    size_t j = i + 1;
    while (j < t.size() && t[j] - t[j - 1] <= head.max_gap_s && std::abs(y[j]) <= fwd) {
      const double nlo = std::min(lo, y[j]), nhi = std::max(hi, y[j]);
      if (nhi - nlo > range) break;
      lo = nlo;
      hi = nhi;
      ++j;
    }
    if (t[j - 1] - t[i] >= o.hold_s) holds_.emplace_back(t[i], t[j - 1]);
    i = j;
  }
}

double HeadContext::OffRoadAhead(size_t i, double angle) const {
  const double to_lo = WrapRad(angle - ahead_lo_[i]), to_hi = WrapRad(angle - ahead_hi_[i]);
  return to_lo < 0 ? to_lo : (to_hi > 0 ? to_hi : 0.0);
}

bool HeadContext::HeadDownAt(double t) const {
  const auto it = std::lower_bound(down_t_.begin(), down_t_.end(), t - window_s_);
  return it != down_t_.end() && *it <= t + window_s_;
}

bool HeadContext::InForwardHold(double t) const {
  const auto it = std::upper_bound(holds_.begin(), holds_.end(), std::make_pair(t, 1e300));
  if (it == holds_.begin()) return false;
  const auto& h = *(it - 1);
  return t >= h.first && t <= h.second;
}

double HeadContext::HeadDownShare(double t0, double t1) const {
  const auto n_all = std::upper_bound(pitch_t_.begin(), pitch_t_.end(), t1) -
                     std::lower_bound(pitch_t_.begin(), pitch_t_.end(), t0);
  if (n_all <= 0) return 0.0;
  const auto n_down = std::upper_bound(down_t_.begin(), down_t_.end(), t1) -
                      std::lower_bound(down_t_.begin(), down_t_.end(), t0);
  return static_cast<double>(n_down) / static_cast<double>(n_all);
}

std::pair<double, double> HeadContext::SideShares(double t0, double t1, double deg) const {
  const auto& t = head_->t;
  const auto b = std::lower_bound(t.begin(), t.end(), t0) - t.begin();
  const auto e = std::upper_bound(t.begin(), t.end(), t1) - t.begin();
  if (e <= b) return {0.0, 0.0};
  const double lim = DegToRad(deg);
  size_t left = 0, right = 0;
  for (auto i = b; i < e; ++i) {
    const double y = rel_yaw_[static_cast<size_t>(i)];
    left += y > lim ? 1 : 0;
    right += y < -lim ? 1 : 0;
  }
  const double n = static_cast<double>(e - b);
  return {static_cast<double>(left) / n, static_cast<double>(right) / n};
}

double HeadContext::ForwardHoldShare(double t0, double t1) const {
  return t1 > t0 ? Overlap(holds_, t0, t1) / (t1 - t0) : 0.0;
}

CaseEvidence ComputeCaseEvidence(const std::vector<DetectionGaze>& detections,
                                 const std::vector<EgoPose>& ego, const HeadContext& head,
                                 double t_start, double t_end, const EvidenceOptions& o) {
  // Group the ROI detections of confirmed tracks by id (time order is kept).
  std::map<int64_t, std::vector<const DetectionGaze*>> tracks;
  for (const DetectionGaze& d : detections) {
    if (d.in_roi && d.id >= 0) tracks[d.id].push_back(&d);
  }
  CaseEvidence ev;
  ev.head_down_share = head.HeadDownShare(t_start, t_end);
  ev.forward_hold_share = head.ForwardHoldShare(t_start, t_end);
  const auto [left, right] = head.SideShares(t_start, t_end, o.side_look_deg);
  ev.look_left_share = left;
  ev.look_right_share = right;
  const double hi = std::max(left, right);
  ev.side_balance = hi > 0 ? std::min(left, right) / hi : 0.0;
  double w_side[2] = {0, 0}, looked_side[2] = {0, 0};
  double w_class[2] = {0, 0}, looked_class[2] = {0, 0};
  double w_all = 0, w_pursuit = 0, ttfg_sum = 0;
  size_t ttfg_n = 0;
  for (const auto& track : tracks) {
    // Not a structured binding: the lambdas below capture `dets`, which clang < 16 refuses.
    const auto& id = track.first;
    const auto& dets = track.second;
    if (dets.size() < static_cast<size_t>(o.min_track_detections)) continue;
    ObjectEvidence ob;
    ob.id = id;
    ob.cls = dets.front()->cls;
    ob.n_detections = dets.size();
    ob.first_seen_t = dets.front()->t;
    ob.last_seen_t = dets.back()->t;
    // Each detection stands for one perception period of this track.
    std::vector<double> dts;
    for (size_t k = 1; k < dets.size(); ++k) dts.push_back(dets[k]->t - dets[k - 1]->t);
    const double period = std::clamp(MedianOf(dts, 0.1), 0.02, 0.5);
    double mean_y = 0.0;
    ob.min_distance_m = 1e300;
    // Pursuit: runs of observed detections in which head and bearing sweep together.
    size_t run_begin = 0;
    bool in_run = false;
    auto close_run = [&](size_t end) {  // run [run_begin, end)
      if (!in_run) return;
      in_run = false;
      const DetectionGaze& a = *dets[run_begin];
      const DetectionGaze& b = *dets[end - 1];
      const double dur = b.t - a.t;
      const double sweep_b = RadToDeg(AngleDiffRad(b.angles.bearing_rad, a.angles.bearing_rad));
      const double sweep_h = RadToDeg(AngleDiffRad(b.head_yaw_rad, a.head_yaw_rad));
      if (dur >= o.pursuit_min_s && std::abs(sweep_b) >= o.pursuit_min_sweep_deg &&
          std::abs(sweep_h) >= o.pursuit_min_sweep_deg && sweep_b * sweep_h > 0) {
        ob.pursuit_s += dur;
      }
    };
    for (size_t k = 0; k < dets.size(); ++k) {
      const DetectionGaze& d = *dets[k];
      mean_y += d.y_m;
      ob.min_distance_m = std::min(ob.min_distance_m, d.angles.distance_m);
      if (ob.cls != ObjectClass::kVehicle && std::abs(d.y_m) <= o.near_path_half_width_m) {
        ob.near_path = true;
      }
      const bool observed = d.has_head && d.zone != GazeZone::kNotObserved;
      if (observed && !head.HeadDownAt(d.t)) {
        if (!in_run) {
          in_run = true;
          run_begin = k;
        }
      } else {
        close_run(k);
      }
    }
    close_run(dets.size());
    mean_y /= static_cast<double>(dets.size());
    ob.side = mean_y >= 0 ? 1 : -1;
    const bool pursued = ob.pursuit_s > 0;
    for (const DetectionGaze* d : dets) {
      if (!d->has_head || d->zone == GazeZone::kNotObserved) continue;
      const bool fv = d->zone == GazeZone::kFocus;
      (fv ? ob.fv_s : ob.pv_s) += period;
      double w = 1.0;
      if (head.HeadDownAt(d->t)) {
        w = 0.0;  // eyes off the road
      } else if (!pursued && head.InForwardHold(d->t)) {
        w = o.incidental_weight;  // lined up with the head, not looked at
      }
      if (w <= 0.0) continue;
      ob.directed_s += w * period * (fv ? 1.0 : o.pv_weight);
      if (std::isnan(ob.first_glance_t) && w >= 1.0) ob.first_glance_t = d->t;
    }
    ob.looked_at = ob.directed_s >= o.min_dwell_s;
    if (!std::isnan(ob.first_glance_t)) {
      ob.time_to_first_glance_s = ob.first_glance_t - ob.first_seen_t;
      ob.unobserved_s = ob.time_to_first_glance_s;
    } else {
      ob.unobserved_s = ob.last_seen_t - ob.first_seen_t + period;
    }
    // Motion in the map frame, from the first and last detection.
    const EgoPose e0 = EgoAt(ego, ob.first_seen_t), e1 = EgoAt(ego, ob.last_seen_t);
    const Vec2 p0 = ToMap(e0, dets.front()->x_m, dets.front()->y_m);
    const Vec2 p1 = ToMap(e1, dets.back()->x_m, dets.back()->y_m);
    const double span = ob.last_seen_t - ob.first_seen_t;
    ob.speed_mps = span >= 1.0 ? std::hypot(p1.x - p0.x, p1.y - p0.y) / span : 0.0;
    // Relevance.
    double w = ob.cls == ObjectClass::kVehicle ? 1.0 : o.vulnerable_weight;
    if (ob.speed_mps >= o.moving_speed_mps) w *= o.moving_weight;
    if (ob.near_path) w *= o.near_path_weight;
    w *= o.proximity_scale_m / (o.proximity_scale_m + ob.min_distance_m);
    ob.relevance = w;
    const int si = ob.side > 0 ? 0 : 1;
    const int ci = ob.cls == ObjectClass::kVehicle ? 0 : 1;
    w_side[si] += w;
    w_class[ci] += w;
    w_all += w;
    if (ob.looked_at) {
      looked_side[si] += w;
      looked_class[ci] += w;
    }
    if (pursued) w_pursuit += w;
    if (!std::isnan(ob.time_to_first_glance_s)) {
      ttfg_sum += ob.time_to_first_glance_s;
      ++ttfg_n;
    }
    ev.objects.push_back(ob);
  }
  ComputeEngagement(UsersOf(detections, ego, o), head, t_start, t_end, o, &ev);
  ev.n_objects = ev.objects.size();
  if (w_side[0] > 0) ev.evidence_left = looked_side[0] / w_side[0];
  if (w_side[1] > 0) ev.evidence_right = looked_side[1] / w_side[1];
  if (w_class[0] > 0) ev.evidence_vehicle = looked_class[0] / w_class[0];
  if (w_class[1] > 0) ev.evidence_pedestrian = looked_class[1] / w_class[1];
  // Both sides count equally: a driver who checks one side only scores at most about half.
  if (!std::isnan(ev.evidence_left) && !std::isnan(ev.evidence_right)) {
    ev.evidence = 0.5 * (ev.evidence_left + ev.evidence_right);
  } else if (!std::isnan(ev.evidence_left)) {
    ev.evidence = ev.evidence_left;
  } else if (!std::isnan(ev.evidence_right)) {
    ev.evidence = ev.evidence_right;
  }
  if (w_all > 0) ev.pursuit_share = w_pursuit / w_all;
  // The decision's components; the smallest sets the score and names the reason.
  // The engagement components (reported; --method heed decides on the content, analysis.cc).
  std::vector<std::pair<double, const char*>> parts = {
      {ev.shift_rate_per_min / o.shift_rate_scale, "scanning"},
      {1.0 - ev.still_off_share / o.still_off_scale, "stares"},
      {1.0 - ev.forward_hold_share / o.engaged_hold_scale, "forward"},
      {1.0 - ev.head_down_share / o.head_down_scale, "eyes_up"},
      {ev.saccade_share / o.saccade_scale, "saccades"}};
  if (ev.both_sides_demanded) {
    parts.emplace_back(
        std::min(ev.engaged_left_share, ev.engaged_right_share) / o.both_sides_engaged_scale,
        "both_ways");
  }
  const auto* worst = &parts[0];
  for (const auto& p : parts) {
    if (p.first < worst->first) worst = &p;
  }
  ev.timing_score = std::clamp(worst->first, 0.0, 1.0);
  ev.timing_limiting = worst->second;
  ev.attention_score = ev.timing_score;
  ev.limiting = worst->second;
  if (ttfg_n > 0) ev.mean_time_to_first_glance_s = ttfg_sum / static_cast<double>(ttfg_n);
  return ev;
}

}  // namespace heed::attention
