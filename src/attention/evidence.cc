#include "heed/attention/evidence.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

EgoPose EgoAt(const std::vector<EgoPose>& ego, double t) { return InterpolateEgo(ego, t); }

Vec2 ToMap(const EgoPose& e, double x, double y) {
  const double c = std::cos(e.heading_rad), s = std::sin(e.heading_rad);
  return {e.x_m + c * x - s * y, e.y_m + s * x + c * y};
}

double MedianOf(std::vector<double> v, double fallback) {
  if (v.empty()) return fallback;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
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

// Bearing, in the vehicle frame at each ego sample, of the ego position `ahead_m` further along
// the driven path (0 when the drive ends before that).
std::vector<double> PathAheadBearing(const std::vector<EgoPose>& ego, double ahead_m) {
  const size_t n = ego.size();
  std::vector<double> cum(n, 0.0), out(n, 0.0);
  for (size_t i = 1; i < n; ++i) {
    cum[i] = cum[i - 1] + std::hypot(ego[i].x_m - ego[i - 1].x_m, ego[i].y_m - ego[i - 1].y_m);
  }
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    j = std::max(j, i);
    while (j + 1 < n && cum[j] - cum[i] < ahead_m) ++j;
    if (cum[j] - cum[i] < 0.5 * ahead_m) continue;  // end of the drive: no path ahead known
    const double dx = ego[j].x_m - ego[i].x_m, dy = ego[j].y_m - ego[i].y_m;
    out[i] = AngleDiffRad(std::atan2(dy, dx), ego[i].heading_rad);
  }
  return out;
}

}  // namespace

std::string EvidenceOptions::Validate() const {
  if (!(min_dwell_s > 0)) return "min_dwell_s must be > 0";
  if (!(pv_weight >= 0 && pv_weight <= 1)) return "pv_weight must be in [0, 1]";
  if (min_track_detections < 1) return "min_track_detections must be >= 1";
  if (!(incidental_weight >= 0 && incidental_weight <= 1)) {
    return "incidental_weight must be in [0, 1]";
  }
  if (!(hold_s > 0 && hold_range_deg > 0)) return "hold_s and hold_range_deg must be > 0";
  if (!(regular_threshold >= 0 && regular_threshold <= 1)) {
    return "regular_threshold must be in [0, 1]";
  }
  if (!(proximity_scale_m > 0)) return "proximity_scale_m must be > 0";
  if (!(evidence_scale > 0 && hold_share_scale > 0 && head_down_scale > 0 &&
        both_sides_scale > 0)) {
    return "the decision scales must be > 0";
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
  const std::vector<double> ahead = PathAheadBearing(ego, o.path_ahead_m);
  rel_yaw_.resize(head.t.size());
  {
    size_t k = 0;
    for (size_t i = 0; i < head.t.size(); ++i) {
      while (k + 1 < ego.size() && ego[k + 1].t <= head.t[i]) ++k;
      const double a = ego.empty() ? 0.0 : ahead[k];
      rel_yaw_[i] = WrapRad(head.yaw_rad[i] - a);
    }
  }
  // Forward holds: maximal runs of conditioned samples without gaps whose yaw relative to the
  // path ahead stays within hold_range_deg and near 0, lasting at least hold_s.
  const auto& t = head.t;
  const auto& y = rel_yaw_;
  const double range = DegToRad(o.hold_range_deg), fwd = DegToRad(o.hold_forward_deg);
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
  const std::pair<double, const char*> parts[] = {
      {ev.evidence / o.evidence_scale, "looked"},
      {1.0 - ev.forward_hold_share / o.hold_share_scale, "forward"},
      {1.0 - ev.head_down_share / o.head_down_scale, "eyes_up"},
      {std::min(ev.look_left_share, ev.look_right_share) / o.both_sides_scale, "both_ways"}};
  const auto* worst = &parts[0];
  for (const auto& p : parts) {
    if (p.first < worst->first) worst = &p;
  }
  ev.attention_score = std::clamp(worst->first, 0.0, 1.0);
  ev.limiting = worst->second;
  if (ttfg_n > 0) ev.mean_time_to_first_glance_s = ttfg_sum / static_cast<double>(ttfg_n);
  return ev;
}

}  // namespace heed::attention
