#include "heed/attention/fixations.h"

#include <algorithm>
#include <cmath>

#include "heed/core/angles.h"

namespace heed::attention {

std::string FixationOptions::Validate() const {
  if (!(speed_half_window_s > 0 && saccade_deg_s > 0 && saccade_noise_k >= 0)) {
    return "the saccade speed and window must be > 0";
  }
  if (!(min_fixation_s >= 0 && max_gap_s > 0 && track_max_gap_s > 0)) {
    return "the fixation times must be > 0";
  }
  if (!(user_rms_deg > 0 && noise_rms_k >= 0 && user_cover > 0 && user_cover <= 1 &&
        constant_margin_deg >= 0 && pursuit_sweep_deg >= 0 && ahead_deg > 0 && down_share > 0 &&
        down_share <= 1 && constant_rms_deg > 0 && off_axis_deg >= 0)) {
    return "the fixation tolerances must be > 0";
  }
  if (!(gain_min > 0 && gain_max >= gain_min && gain_step > 0 && lag_max_s >= 0 &&
        lag_step_s > 0 && calib_sigma_deg > 0 && calib_min_off_deg >= 0)) {
    return "the head calibration grid must be positive";
  }
  return {};
}

const char* ContentName(Content c) {
  switch (c) {
    case Content::kPursuit: return "pursuit";
    case Content::kStillUser: return "still_user";
    case Content::kAhead: return "ahead";
    case Content::kNothing: return "nothing";
    case Content::kUnexplained: return "unexplained";
    case Content::kDown: return "down";
  }
  return "unexplained";
}

bool SceneTrack::At(double q, double max_gap_s, double* bearing, double* half_width) const {
  if (t.empty() || q < t.front() || q > t.back()) return false;
  const size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), q) - t.begin());
  if (k == t.size()) {  // q == t.back()
    *bearing = bearing_rad.back();
    *half_width = half_width_rad.back();
    return true;
  }
  const size_t j = k - 1;
  const double span = t[k] - t[j];
  if (span > max_gap_s) return false;
  const double u = span > 0 ? (q - t[j]) / span : 0.0;
  *bearing = bearing_rad[j] + u * AngleDiffRad(bearing_rad[k], bearing_rad[j]);
  *half_width = half_width_rad[j] + u * (half_width_rad[k] - half_width_rad[j]);
  return true;
}

std::vector<Fixation> SegmentFixations(const SceneHead& h, const FixationOptions& o) {
  const auto& t = h.t;
  const auto& y = h.yaw_rad;
  const size_t n = t.size();
  std::vector<Fixation> out;
  if (n < 2) return out;
  // Yaw speed over +-speed_half_window_s; a saccade when above the mark and the noise.
  const double hw = o.speed_half_window_s;
  const double thr = std::max(o.saccade_deg_s,
                              o.saccade_noise_k * std::sqrt(2.0) * h.noise_deg / (2 * hw));
  std::vector<uint8_t> sacc(n, 0);
  for (size_t i = 0, lo = 0, hi = 0; i < n; ++i) {
    while (t[lo] < t[i] - hw) ++lo;
    if (hi < i) hi = i;
    while (hi + 1 < n && t[hi + 1] <= t[i] + hw) ++hi;
    if (hi <= lo || t[hi] - t[lo] <= 0) continue;
    const double v = std::abs(RadToDeg(AngleDiffRad(y[hi], y[lo]))) / (t[hi] - t[lo]);
    sacc[i] = v >= thr ? 1 : 0;
  }
  for (size_t i = 0; i < n;) {
    if (sacc[i]) {
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < n && !sacc[j] && t[j] - t[j - 1] <= o.max_gap_s) ++j;
    if (t[j - 1] - t[i] >= o.min_fixation_s) {
      Fixation f;
      f.begin = i;
      f.end = j;
      f.t0 = t[i];
      f.t1 = t[j - 1];
      out.push_back(f);
    }
    i = j;
  }
  return out;
}

namespace {

// Off the (gain-scaled, biased) road ahead, deg: 0 inside its span.
double OffAheadDeg(const SceneHead& h, size_t i, const HeadCalibration& c) {
  const double a = RadToDeg(h.yaw_rad[i]) - c.bias_deg;
  const double lo = c.gain * RadToDeg(h.ahead_lo_rad[i]), hi = c.gain * RadToDeg(h.ahead_hi_rad[i]);
  return a < lo ? a - lo : (a > hi ? a - hi : 0.0);
}

// Residual of head sample yaw (deg) to a road user at bearing b and half-width w (rad), deg.
double ResidualDeg(double yaw_deg, double b, double w, const HeadCalibration& c) {
  const double p = c.gain * RadToDeg(b) + c.bias_deg;
  return std::max(0.0, std::abs(yaw_deg - p) - c.gain * RadToDeg(w));
}

}  // namespace

HeadCalibration CalibrateHead(const std::vector<Scene>& scenes, const FixationOptions& o) {
  const int n_lag = static_cast<int>(std::floor(o.lag_max_s / o.lag_step_s + 1e-9)) + 1;
  const int n_gain = static_cast<int>(std::floor((o.gain_max - o.gain_min) / o.gain_step + 1e-9)) + 1;
  // Per usable head sample: its yaw, its weight (time), and for each lag the bearings and
  // half-widths of the moving road users in view then.
  struct Cand {
    float b[32], w[32];
  };
  struct Sample {
    double yaw_deg, dt;
    std::vector<Cand> users;  // one per moving road user in view at every lag
  };
  if (n_lag > 32) return {};
  std::vector<Sample> samples;
  for (const Scene& s : scenes) {
    const SceneHead& h = s.head;
    HeadCalibration unit;
    for (const Fixation& f : s.fixations) {
      for (size_t i = f.begin; i < f.end; ++i) {
        if (h.down[i]) continue;
        if (std::abs(OffAheadDeg(h, i, unit)) < o.calib_min_off_deg) continue;
        Sample smp;
        smp.yaw_deg = RadToDeg(h.yaw_rad[i]);
        smp.dt = i + 1 < f.end ? std::min(h.t[i + 1] - h.t[i], 0.2) : 0.0;
        if (smp.dt <= 0) continue;
        for (const SceneTrack& tr : s.tracks) {
          if (!tr.moving) continue;
          Cand c;
          bool ok = true;
          for (int l = 0; l < n_lag && ok; ++l) {
            double b = 0, w = 0;
            ok = tr.At(h.t[i] - l * o.lag_step_s, o.track_max_gap_s, &b, &w);
            c.b[l] = static_cast<float>(RadToDeg(b));
            c.w[l] = static_cast<float>(RadToDeg(w));
          }
          if (ok) smp.users.push_back(c);
        }
        if (!smp.users.empty()) samples.push_back(std::move(smp));
      }
    }
  }
  HeadCalibration best;
  if (samples.empty()) return best;
  const double inv2s2 = 1.0 / (2 * o.calib_sigma_deg * o.calib_sigma_deg);
  auto search = [&](double bias, HeadCalibration* out) {
    double best_score = -1;
    for (int gi = 0; gi < n_gain; ++gi) {
      const double g = o.gain_min + gi * o.gain_step;
      for (int l = 0; l < n_lag; ++l) {
        double score = 0;
        for (const Sample& s : samples) {
          double m = 0;
          for (const Cand& c : s.users) {
            const double r = s.yaw_deg - bias - g * c.b[l];  // to the centre: the gaze aims there
            m = std::max(m, std::exp(-r * r * inv2s2));
          }
          score += m * s.dt;
        }
        if (score > best_score + 1e-12) {
          best_score = score;
          out->gain = g;
          out->lag_s = l * o.lag_step_s;
        }
      }
    }
    out->bias_deg = bias;
  };
  search(0.0, &best);
  // The head's neutral bias: the median residual of the samples on a road user at those values.
  {
    const int l = static_cast<int>(std::lround(best.lag_s / o.lag_step_s));
    std::vector<double> res;
    for (const Sample& s : samples) {
      double bestr = 1e300, signed_r = 0;
      for (const Cand& c : s.users) {
        const double d = s.yaw_deg - best.gain * c.b[l];
        const double r = std::abs(d);
        if (r < bestr) {
          bestr = r;
          signed_r = d;
        }
      }
      if (bestr <= 2 * o.calib_sigma_deg) res.push_back(signed_r);
    }
    if (res.size() >= 20) {
      std::nth_element(res.begin(), res.begin() + static_cast<long>(res.size() / 2), res.end());
      const double bias = std::clamp(res[res.size() / 2], -6.0, 6.0);
      search(bias, &best);
    }
  }
  const int l = static_cast<int>(std::lround(best.lag_s / o.lag_step_s));
  for (const Sample& s : samples) {
    for (const Cand& c : s.users) {
      const double r = std::abs(s.yaw_deg - best.bias_deg - best.gain * c.b[l]);
      if (r <= o.calib_sigma_deg) {
        best.support_s += s.dt;
        break;
      }
    }
  }
  return best;
}

void ExplainFixations(const SceneHead& h, const std::vector<SceneTrack>& tracks,
                      const HeadCalibration& cal, const FixationOptions& o,
                      std::vector<Fixation>* fixations) {
  const double tol_user = o.user_rms_deg + o.noise_rms_k * h.noise_deg;
  const double tol_const = o.constant_rms_deg + o.noise_rms_k * h.noise_deg;
  for (Fixation& f : *fixations) {
    const size_t m = f.end - f.begin;
    size_t n_down = 0;
    double mean = 0, off = 0, signed_off = 0;
    for (size_t i = f.begin; i < f.end; ++i) {
      n_down += h.down[i] ? 1 : 0;
      mean += RadToDeg(h.yaw_rad[i]);
      const double d = OffAheadDeg(h, i, cal);
      off += std::abs(d);
      signed_off += d;
    }
    mean /= static_cast<double>(m);
    off /= static_cast<double>(m);
    signed_off /= static_cast<double>(m);
    double var = 0;
    for (size_t i = f.begin; i < f.end; ++i) {
      const double d = RadToDeg(h.yaw_rad[i]) - mean;
      var += d * d;
    }
    f.constant_rms_deg = std::sqrt(var / static_cast<double>(m));
    f.off_axis = off >= o.off_axis_deg;
    f.side = f.off_axis ? (signed_off > 0 ? 1 : -1) : 0;
    // What there was to see to each side: moving road users beyond the road ahead at mid-fixation.
    f.demand_left = f.demand_right = false;
    {
      const size_t mid = (f.begin + f.end) / 2;
      const double tm = h.t[mid];
      const double lo = RadToDeg(h.ahead_lo_rad[mid]), hi = RadToDeg(h.ahead_hi_rad[mid]);
      for (const SceneTrack& tr : tracks) {
        double b, w;
        if (!tr.moving || !tr.At(tm, o.track_max_gap_s, &b, &w)) continue;
        const double bd = RadToDeg(b);
        if (bd > hi + o.off_axis_deg) f.demand_left = true;
        if (bd < lo - o.off_axis_deg) f.demand_right = true;
      }
    }
    // The road user whose scaled, delayed bearing trajectory the yaw follows best.
    double best_rms = 1e300, best_sweep = 0;
    int64_t best_id = -1;
    bool best_moving = false;
    for (const SceneTrack& tr : tracks) {
      if (tr.t.empty() || tr.t.back() < f.t0 - cal.lag_s || tr.t.front() > f.t1 - cal.lag_s) {
        continue;
      }
      size_t covered = 0;
      double ss = 0, bmin = 1e300, bmax = -1e300;
      for (size_t i = f.begin; i < f.end; ++i) {
        double b, w;
        if (!tr.At(h.t[i] - cal.lag_s, o.track_max_gap_s, &b, &w)) continue;
        ++covered;
        const double r = ResidualDeg(RadToDeg(h.yaw_rad[i]), b, w, cal);
        ss += r * r;
        bmin = std::min(bmin, RadToDeg(b));
        bmax = std::max(bmax, RadToDeg(b));
      }
      if (covered < 2 || static_cast<double>(covered) < o.user_cover * static_cast<double>(m)) {
        continue;
      }
      const double rms = std::sqrt(ss / static_cast<double>(covered));
      if (rms < best_rms) {
        best_rms = rms;
        best_id = tr.id;
        best_moving = tr.moving;
        best_sweep = cal.gain * (bmax - bmin);
      }
    }
    f.user_rms_deg = best_id >= 0 ? best_rms : -1.0;
    f.track = -1;
    f.moving_user = false;
    const bool on_user = best_id >= 0 && best_rms <= tol_user &&
                         best_rms <= f.constant_rms_deg + o.constant_margin_deg;
    const bool pursuit = on_user && best_sweep >= o.pursuit_sweep_deg;
    if (static_cast<double>(n_down) >= o.down_share * static_cast<double>(m)) {
      f.content = Content::kDown;
    } else if (off <= o.ahead_deg) {
      f.content = Content::kAhead;
    } else if (on_user) {
      f.content = pursuit ? Content::kPursuit : Content::kStillUser;
      f.track = best_id;
      f.moving_user = best_moving;
    } else if (f.constant_rms_deg <= tol_const) {
      f.content = Content::kNothing;
    } else {
      f.content = Content::kUnexplained;
    }
  }
}

ContentEvidence SummariseFixations(const std::vector<Fixation>& fixations) {
  ContentEvidence e;
  double s[6] = {0, 0, 0, 0, 0, 0};
  double moving_s = 0;
  std::vector<int64_t> users;
  for (const Fixation& f : fixations) {
    const double d = f.t1 - f.t0;
    s[static_cast<int>(f.content)] += d;
    if (f.track >= 0 && f.moving_user) moving_s += d;
    if (f.side > 0) e.look_left_s += d;
    if (f.side < 0) e.look_right_s += d;
    if (f.demand_left) e.demand_left_s += d;
    if (f.demand_right) e.demand_right_s += d;
    e.fixation_s += d;
    if (f.track >= 0) users.push_back(f.track);
    if (f.content == Content::kNothing && f.off_axis) ++e.nothing_looks;
  }
  e.fixations = fixations.size();
  std::sort(users.begin(), users.end());
  e.users_looked = static_cast<size_t>(std::unique(users.begin(), users.end()) - users.begin());
  if (e.fixation_s > 0) {
    e.pursuit_share = s[0] / e.fixation_s;
    e.still_user_share = s[1] / e.fixation_s;
    e.ahead_share = s[2] / e.fixation_s;
    e.nothing_share = s[3] / e.fixation_s;
    e.unexplained_share = s[4] / e.fixation_s;
    e.down_share = s[5] / e.fixation_s;
    e.moving_user_share = moving_s / e.fixation_s;
    e.static_user_share = (s[0] + s[1] - moving_s) / e.fixation_s;
  }
  return e;
}

double SideCoverage(const ContentEvidence& e, double min_demand_s) {
  if (e.demand_left_s < min_demand_s || e.demand_right_s < min_demand_s) return 1.0;
  const double hi = std::max(e.look_left_s, e.look_right_s);
  return hi > 0 ? std::min(e.look_left_s, e.look_right_s) / hi : 0.0;
}

}  // namespace heed::attention
