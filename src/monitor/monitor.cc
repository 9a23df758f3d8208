#include "heed/monitor/monitor.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "heed/core/angles.h"

namespace heed::monitor {
namespace {

// Durations are compared with this slack so that times like 0.1 * k reach their thresholds.
constexpr double kEps = 1e-9;
constexpr double kInf = std::numeric_limits<double>::infinity();

uint32_t Bit(Kind k) { return 1u << static_cast<unsigned>(k); }

std::string KindsText(uint32_t mask) {
  std::string s;
  for (Kind k : {Kind::kDistraction, Kind::kVats, Kind::kUnattended, Kind::kUnavailable}) {
    if ((mask & Bit(k)) == 0) continue;
    if (!s.empty()) s += "+";
    s += KindName(k);
  }
  return s;
}

}  // namespace

const char* PolicyName(Policy p) { return p == Policy::kHeadOnly ? "head-only" : "object-aware"; }

bool ParsePolicy(const std::string& name, Policy* out) {
  if (name == "object-aware") {
    *out = Policy::kObjectAware;
  } else if (name == "head-only") {
    *out = Policy::kHeadOnly;
  } else {
    return false;
  }
  return true;
}

const char* LevelName(Level l) {
  switch (l) {
    case Level::kLow:
      return "low";
    case Level::kHigh:
      return "high";
    case Level::kInfo:
      break;
  }
  return "info";
}

const char* KindName(Kind k) {
  switch (k) {
    case Kind::kDistraction:
      return "distraction";
    case Kind::kVats:
      return "vats";
    case Kind::kUnattended:
      return "unattended";
    case Kind::kUnavailable:
      return "unavailable";
    case Kind::kRestored:
      return "restored";
    case Kind::kWarning:
      return "warning";
    case Kind::kReset:
      return "reset";
  }
  return "warning";
}

std::string MonitorOptions::Validate() const {
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) return "min_confidence must be in [0, 1]";
  struct Positive {
    const char* name;
    double v;
  };
  const Positive positive[] = {
      {"sample_hold_s", sample_hold_s},
      {"run_max_gap_s", run_max_gap_s},
      {"away_yaw_deg", away_yaw_deg},
      {"perception_max_age_s", perception_max_age_s},
      {"distraction_s", distraction_s},
      {"vats_window_s", vats_window_s},
      {"vats_away_s", vats_away_s},
      {"unattended_s", unattended_s},
      {"speed_window_s", speed_window_s},
      {"association_radius_m", association_radius_m},
      {"track_max_miss_s", track_max_miss_s},
      {"unavailable_after_s", unavailable_after_s},
      {"answer_on_road_s", answer_on_road_s},
      {"answer_within_s", answer_within_s},
      {"reset_on_road_s", reset_on_road_s},
  };
  for (const Positive& p : positive) {
    if (!(p.v > 0.0) || !std::isfinite(p.v)) return fmt::format("{} must be > 0", p.name);
  }
  const Positive non_negative[] = {{"glance_off_axis_deg", glance_off_axis_deg},
                                   {"look_back_s", look_back_s},
                                   {"moving_min_speed_mps", moving_min_speed_mps}};
  for (const Positive& p : non_negative) {
    if (!(p.v >= 0.0) || !std::isfinite(p.v)) return fmt::format("{} must be >= 0", p.name);
  }
  if (!std::isfinite(away_pitch_deg)) return "away_pitch_deg must be finite";
  if (!(vats_away_s <= vats_window_s)) return "vats_away_s must be <= vats_window_s";
  if (const std::string e = gaze.Validate(); !e.empty()) return "gaze: " + e;
  return {};
}

std::string FormatEvent(const MonitorEvent& e) {
  return fmt::format("{:.6f},{},{},{}", e.t, LevelName(e.level), KindName(e.kind), e.detail);
}

Monitor::Monitor(const MonitorOptions& options, std::vector<Site> sites, Vec2 eye_m)
    : o_(options), sites_(std::move(sites)), eye_m_(eye_m) {}

std::vector<MonitorEvent> Monitor::TakeEvents() {
  std::vector<MonitorEvent> out;
  out.swap(events_);
  return out;
}

void Monitor::Emit(double t, Level level, Kind kind, std::string detail) {
  std::replace(detail.begin(), detail.end(), ',', ';');
  events_.push_back({t, level, kind, std::move(detail)});
  ++counts_.events;
}

void Monitor::SetLevel(double t, Level level, const std::string& why) {
  level_ = level;
  state_.level = level;
  if (level == Level::kInfo) {
    Emit(t, Level::kInfo, Kind::kReset, why);
    kinds_mask_ = 0;
    answered_ = false;
    warn_t_ = kNaN;
  } else {
    Emit(t, level, Kind::kWarning, why);
  }
}

void Monitor::RuleFired(double t, Kind kind, std::string detail) {
  Emit(t, Level::kInfo, kind, std::move(detail));
  const uint32_t bit = Bit(kind);
  if (level_ == Level::kInfo) {
    kinds_mask_ = bit;
    SetLevel(t, Level::kLow, fmt::format("low: {}", KindName(kind)));
  } else if (level_ == Level::kLow && (kinds_mask_ & bit) == 0) {
    SetLevel(t, Level::kHigh,
             fmt::format("high: {} joined {}", KindName(kind), KindsText(kinds_mask_)));
  }
  kinds_mask_ |= bit;
  warn_t_ = t;  // a rule (again) re-arms the answer timer and restarts the reset clock
  answered_ = false;
}

Status Monitor::Enter(double t, const char* what) {
  if (!std::isfinite(t)) return InvalidInput(fmt::format("{} time is not finite", what));
  if (t < stream_t_) {
    return InvalidInput(fmt::format("{} at {:.6f} is before the stream time {:.6f}", what, t,
                                    stream_t_));
  }
  FireTimers(t);
  stream_t_ = t;
  state_.stream_t = t;
  return Status::Ok();
}

void Monitor::FireTimers(double t) {
  while (true) {
    const double t_unavailable = have_kept_ && !unavailable_
                                     ? last_kept_t_ + o_.unavailable_after_s
                                     : kInf;
    const double t_escalate =
        level_ == Level::kLow && !answered_ ? warn_t_ + o_.answer_within_s : kInf;
    const double next = std::min(t_unavailable, t_escalate);
    if (!(next < t)) return;  // a timer fires once the stream passes it
    if (t_unavailable <= t_escalate) {
      unavailable_ = true;
      state_.available = false;
      if (last_away_) AddAwayInterval(last_kept_t_, last_kept_t_ + o_.sample_hold_s);
      last_away_ = false;
      in_run_ = false;
      state_.in_run = false;
      state_.away = false;
      stretch_start_t_ = kNaN;
      RuleFired(t_unavailable, Kind::kUnavailable,
                fmt::format("no kept head sample since {:.6f}", last_kept_t_));
    } else {
      SetLevel(t_escalate, Level::kHigh,
               fmt::format("high: {} not answered within {:.1f} s", KindsText(kinds_mask_),
                           o_.answer_within_s));
    }
  }
}

Status Monitor::AdvanceTo(double t) { return Enter(t, "advance"); }

void Monitor::AddAwayInterval(double a, double b) {
  if (!(b > a)) return;
  away_intervals_.emplace_back(a, b);
  away_in_window_s_ += b - a;
}

Status Monitor::OnEgo(const EgoPose& e) {
  HEED_RETURN_IF_ERROR(Enter(e.t, "ego pose"));
  ++counts_.ego;
  if (have_ego_ && e.t > ego_.t) {
    ego_prev_ = ego_;
    have_ego_prev_ = true;
  }
  ego_ = e;
  have_ego_ = true;
  return Status::Ok();
}

EgoPose Monitor::EgoAt(double t) const {
  if (!have_ego_) return {};
  // The latest pose, extrapolated to t with the motion between the last two poses (causal).
  double x = ego_.x_m, y = ego_.y_m, h = ego_.heading_rad;
  if (have_ego_prev_) {
    const double dt_poses = ego_.t - ego_prev_.t;
    const double dt = std::clamp(t - ego_.t, 0.0, o_.track_max_miss_s);
    if (dt_poses > 0.0 && dt > 0.0) {
      x += (ego_.x_m - ego_prev_.x_m) / dt_poses * dt;
      y += (ego_.y_m - ego_prev_.y_m) / dt_poses * dt;
      h += AngleDiffRad(ego_.heading_rad, ego_prev_.heading_rad) / dt_poses * dt;
    }
  }
  return {.t = t, .x_m = x, .y_m = y, .heading_rad = h};
}

bool Monitor::EgoAtSite(double t) const {
  if (sites_.empty()) return true;
  if (!have_ego_) return false;
  const EgoPose pose = EgoAt(t);
  const Vec2 p{pose.x_m, pose.y_m};
  for (const Site& s : sites_) {
    if (s.bounds.Contains(p) && PointInSite(s, p)) return true;
  }
  return false;
}

Status Monitor::OnPerception(double t, std::span<const Detection> detections) {
  for (const Detection& d : detections) {
    if (d.t != t) {
      return InvalidInput(fmt::format("perception step at {:.6f} holds a detection at {:.6f}", t,
                                      d.t));
    }
  }
  HEED_RETURN_IF_ERROR(Enter(t, "perception step"));
  ++counts_.steps;
  counts_.detections += detections.size();
  step_t_ = t;
  state_.step_t = t;
  const bool at_site = EgoAtSite(t);
  const EgoPose pose = EgoAt(t);
  const bool object_aware = o_.policy == Policy::kObjectAware;

  // Association: by track id, else nearest neighbour among id-less tracks of the same class.
  std::vector<int64_t> keys(detections.size(), 0);
  std::vector<Vec2> map(detections.size());
  struct Pair {
    double dist;
    size_t det;
    int64_t key;
  };
  std::vector<Pair> pairs;
  for (size_t i = 0; i < detections.size(); ++i) {
    const Detection& d = detections[i];
    map[i] = MapFromVehicle(pose, {d.x_m, d.y_m});
    if (d.cls == ObjectClass::kUnknown) continue;
    if (d.id >= 0) {
      keys[i] = d.id;
      continue;
    }
    keys[i] = -1;  // to associate
    for (const auto& [key, tr] : tracks_) {
      if (key >= 0 || tr.cls != d.cls || tr.last_seen_t >= t) continue;
      const double dist = std::hypot(tr.map_m.x - map[i].x, tr.map_m.y - map[i].y);
      if (dist <= o_.association_radius_m) pairs.push_back({dist, i, key});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.dist != b.dist ? a.dist < b.dist : (a.det != b.det ? a.det < b.det : a.key > b.key);
  });
  std::vector<int64_t> taken;
  for (const Pair& p : pairs) {
    if (keys[p.det] != -1) continue;
    if (std::find(taken.begin(), taken.end(), p.key) != taken.end()) continue;
    keys[p.det] = p.key;
    taken.push_back(p.key);
  }
  for (size_t i = 0; i < detections.size(); ++i) {
    const Detection& d = detections[i];
    if (d.cls == ObjectClass::kUnknown) continue;
    if (keys[i] == -1) keys[i] = next_synthetic_--;
    Track& tr = tracks_[keys[i]];
    if (tr.history.empty()) {
      tr.key = keys[i];
      tr.cls = d.cls;
    }
    tr.det = d;
    tr.map_m = map[i];
    tr.last_seen_t = t;
    tr.history.emplace_back(t, map[i]);
    while (tr.history.size() > 2 && t - tr.history[1].first >= o_.speed_window_s) {
      tr.history.pop_front();
    }
    const auto& [t0, p0] = tr.history.front();
    if (t - t0 >= o_.speed_window_s - kEps) {
      tr.moving = std::hypot(map[i].x - p0.x, map[i].y - p0.y) / (t - t0) > o_.moving_min_speed_mps;
    }
    tr.in_roi = attention::InRoi(d, eye_m_, o_.gaze);
    const bool vulnerable = d.cls == ObjectClass::kPedestrian ||
                            (d.cls == ObjectClass::kCyclist && o_.gaze.cyclists_as_pedestrians);
    tr.relevant = tr.in_roi && (vulnerable || (tr.moving && at_site));
  }

  // ROI stretches, lost tracks, and the unattended rule.
  std::vector<int64_t> fired;
  state_.users.clear();
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    Track& tr = it->second;
    if (t - tr.last_seen_t > o_.track_max_miss_s + kEps) {
      it = tracks_.erase(it);
      continue;
    }
    const bool seen = tr.last_seen_t == t;
    if (seen && tr.relevant) {
      if (std::isnan(tr.roi_since_t) || t - tr.roi_last_t > o_.track_max_miss_s + kEps) {
        tr.roi_since_t = t;
        tr.unattended = false;
      }
      tr.roi_last_t = t;
      const double since = std::fmax(tr.roi_since_t, tr.last_glance_t);
      if (object_aware && !tr.unattended && t - since >= o_.unattended_s - kEps) {
        tr.unattended = true;
        fired.push_back(tr.key);
      }
    } else if (!std::isnan(tr.roi_last_t) && t - tr.roi_last_t > o_.track_max_miss_s + kEps) {
      tr.roi_since_t = kNaN;  // left the ROI (or stopped counting): the stretch ends
      tr.unattended = false;
    }
    if (!seen) {
      ++it;
      continue;
    }
    state_.users.push_back({tr.key, tr.cls, tr.det.x_m, tr.det.y_m, tr.in_roi, tr.relevant,
                            false, tr.unattended});
    ++it;
  }
  std::sort(state_.users.begin(), state_.users.end(),
            [](const RoadUserView& a, const RoadUserView& b) { return a.track < b.track; });
  std::sort(fired.begin(), fired.end());
  for (int64_t key : fired) {
    const Track& tr = tracks_.at(key);
    RuleFired(t, Kind::kUnattended,
              fmt::format("{} {} at ({:.1f} {:.1f}) m in the ROI {:.1f} s without a glance",
                          ObjectClassName(tr.cls), key, tr.det.x_m, tr.det.y_m,
                          t - std::fmax(tr.roi_since_t, tr.last_glance_t)));
  }
  return Status::Ok();
}

// Glances of a kept head sample at the road users of the latest step; true when one is within
// FV/PV of any road user in the ROI (then a turned head is attention, not away).
void Monitor::UpdateGlances(double t, double yaw_rad) {
  const bool fresh = !std::isnan(step_t_) && t - step_t_ <= o_.perception_max_age_s + kEps;
  const double limit = DegToRad(o_.glance_off_axis_deg);
  for (RoadUserView& u : state_.users) u.glanced = false;
  if (!fresh) return;
  size_t ui = 0;
  for (auto& [key, tr] : tracks_) {
    if (tr.last_seen_t != step_t_ || !tr.in_roi) continue;
    const attention::ObjectAngles a = attention::ComputeAngles(tr.det, eye_m_, o_.gaze);
    if (attention::OffAxisRad(a, yaw_rad) > limit + kEps) continue;
    tr.last_glance_t = t;
    if (tr.unattended) {
      tr.unattended = false;
      last_pending_cleared_t_ = t;
    }
    // Mirror into the view (users are sorted by track).
    const auto v = std::lower_bound(
        state_.users.begin(), state_.users.end(), key,
        [](const RoadUserView& u, int64_t k) { return u.track < k; });
    if (v != state_.users.end() && v->track == key) {
      v->glanced = true;
      v->unattended = false;
    }
    if (!o_.excuse_relevant_only || tr.relevant) ++ui;
  }
  glanced_any_ = ui > 0;
}

bool Monitor::Away(const HeadSample& h) const {
  if (std::isfinite(h.pitch_deg) && h.pitch_deg < o_.away_pitch_deg) return true;
  if (std::abs(WrapDeg(h.yaw_deg)) <= o_.away_yaw_deg) return false;
  if (o_.policy == Policy::kHeadOnly) return true;
  return !glanced_any_;
}

bool Monitor::PendingUnattended() const {
  for (const auto& [key, tr] : tracks_) {
    if (tr.unattended) return true;
  }
  return false;
}

void Monitor::CheckAnswerAndReset(double t) {
  if (level_ == Level::kInfo || in_run_ || std::isnan(stretch_start_t_)) return;
  if (PendingUnattended()) return;
  const double since = std::max({stretch_start_t_, last_pending_cleared_t_, warn_t_});
  const double on_road = t - since;
  if (level_ == Level::kLow && !answered_ && on_road >= o_.answer_on_road_s - kEps) {
    answered_ = true;
  }
  if (on_road >= o_.reset_on_road_s - kEps) {
    SetLevel(t, Level::kInfo, fmt::format("on the road {:.1f} s", o_.reset_on_road_s));
  }
}

Status Monitor::OnHead(const HeadSample& h) {
  HEED_RETURN_IF_ERROR(Enter(h.t, "head sample"));
  ++counts_.head;
  const bool kept = std::isfinite(h.yaw_deg) && h.confidence >= o_.min_confidence;
  if (!kept) return Status::Ok();
  ++counts_.head_kept;
  const double t = h.t;
  if (have_kept_ && last_away_) {
    AddAwayInterval(last_kept_t_, std::min(t, last_kept_t_ + o_.sample_hold_s));
  }
  if (have_kept_ && t - last_kept_t_ > o_.run_max_gap_s + kEps) {
    in_run_ = false;  // a gap ends an away run, and an on-road stretch
    stretch_start_t_ = kNaN;
  }
  if (unavailable_) {
    unavailable_ = false;
    Emit(t, Level::kInfo, Kind::kRestored,
         fmt::format("head sample after {:.1f} s", t - last_kept_t_));
  }
  const double yaw_rad = DegToRad(h.yaw_deg);
  glanced_any_ = false;
  if (o_.policy == Policy::kObjectAware) UpdateGlances(t, yaw_rad);
  const bool away = Away(h);

  // The vats window [t - window, t] of away time.
  while (!away_intervals_.empty() && away_intervals_.front().second <= t - o_.vats_window_s) {
    away_in_window_s_ -= away_intervals_.front().second - away_intervals_.front().first;
    away_intervals_.pop_front();
  }
  double away_s = away_in_window_s_;
  if (!away_intervals_.empty()) {
    away_s -= std::max(0.0, t - o_.vats_window_s - away_intervals_.front().first);
  }
  if (away_intervals_.empty()) away_in_window_s_ = 0.0;  // no drift from the running sum

  if (away) {
    stretch_start_t_ = kNaN;
    if (!in_run_) {
      in_run_ = true;
      run_start_t_ = t;
      run_distracted_ = false;
    } else if (!run_distracted_ && t - run_start_t_ >= o_.distraction_s - kEps) {
      run_distracted_ = true;
      RuleFired(t, Kind::kDistraction,
                fmt::format("away {:.2f} s since {:.6f}", t - run_start_t_, run_start_t_));
    }
  } else {
    if (std::isnan(stretch_start_t_)) stretch_start_t_ = t;
    if (in_run_ && t - stretch_start_t_ >= o_.look_back_s - kEps) in_run_ = false;
  }
  if (!vats_active_ && away_s >= o_.vats_away_s - kEps) {
    vats_active_ = true;
    RuleFired(t, Kind::kVats,
              fmt::format("away {:.2f} s within the last {:.0f} s", away_s, o_.vats_window_s));
  } else if (vats_active_ && away_s < o_.vats_away_s - kEps) {
    vats_active_ = false;
  }
  have_kept_ = true;
  last_kept_t_ = t;
  last_away_ = away;
  if (!away) CheckAnswerAndReset(t);

  state_.head_t = t;
  state_.yaw_deg = h.yaw_deg;
  state_.pitch_deg = h.pitch_deg;
  state_.away = away;
  state_.in_run = in_run_;
  state_.available = true;
  return Status::Ok();
}

}  // namespace heed::monitor
