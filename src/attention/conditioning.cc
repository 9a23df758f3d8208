#include "heed/attention/conditioning.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

// Median of v (modified in place), averaging the two middle values for even sizes (numpy).
double Median(std::vector<double>& v) {
  const size_t n = v.size();
  const size_t mid = n / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  const double hi = v[mid];
  if (n % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + static_cast<long>(mid));
  return 0.5 * (lo + hi);
}

}  // namespace

std::string HeadConditioningOptions::Validate() const {
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) return "min_confidence must be in [0, 1]";
  if (!(hampel_half_window_s > 0.0)) return "hampel_half_window_s must be > 0";
  if (hampel_min_samples < 1) return "hampel_min_samples must be >= 1";
  if (!(hampel_n_sigma > 0.0)) return "hampel_n_sigma must be > 0";
  if (!(hampel_min_threshold_deg >= 0.0)) return "hampel_min_threshold_deg must be >= 0";
  if (!(smoothing_half_window_s >= 0.0)) return "smoothing_half_window_s must be >= 0";
  if (!(max_gap_s >= 0.0)) return "max_gap_s must be >= 0";
  return {};
}

ConditionedHead ConditionHeadYaw(const std::vector<HeadSample>& head,
                                 const HeadConditioningOptions& o) {
  ConditionedHead out;
  out.n_input = head.size();
  out.max_gap_s = o.max_gap_s;
  // Step 1: finite yaw with enough confidence.
  std::vector<double> t, y;
  t.reserve(head.size());
  y.reserve(head.size());
  for (const HeadSample& h : head) {
    if (std::isfinite(h.yaw_deg) && h.confidence >= o.min_confidence) {
      t.push_back(h.t);
      y.push_back(h.yaw_deg);
    }
  }
  out.n_invalid = head.size() - t.size();
  const size_t n = t.size();
  // Step 2: Hampel filter, every decision on the step-1 samples.
  std::vector<char> keep(n, 1);
  std::vector<double> window, dev;
  size_t lo = 0, hi = 0;  // window [lo, hi)
  for (size_t i = 0; i < n; ++i) {
    while (t[i] - t[lo] > o.hampel_half_window_s) ++lo;
    if (hi < i + 1) hi = i + 1;
    while (hi < n && t[hi] - t[i] <= o.hampel_half_window_s) ++hi;
    const size_t count = hi - lo;
    if (count < static_cast<size_t>(o.hampel_min_samples)) continue;
    window.assign(y.begin() + static_cast<long>(lo), y.begin() + static_cast<long>(hi));
    const double m = Median(window);
    dev.resize(count);
    for (size_t k = 0; k < count; ++k) dev[k] = std::abs(y[lo + k] - m);
    const double s = 1.4826 * Median(dev);
    if (std::abs(y[i] - m) > std::max(o.hampel_n_sigma * s, o.hampel_min_threshold_deg)) {
      keep[i] = 0;
    }
  }
  std::vector<double> t2, y2;
  t2.reserve(n);
  y2.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (keep[i] != 0) {
      t2.push_back(t[i]);
      y2.push_back(y[i]);
    }
  }
  out.n_outliers = n - t2.size();
  // Step 3: centred moving average over the survivors.
  const size_t m = t2.size();
  out.t = t2;
  out.yaw_rad.resize(m);
  lo = 0;
  hi = 0;
  for (size_t i = 0; i < m; ++i) {
    while (t2[i] - t2[lo] > o.smoothing_half_window_s) ++lo;
    if (hi < i + 1) hi = i + 1;
    while (hi < m && t2[hi] - t2[i] <= o.smoothing_half_window_s) ++hi;
    double sum = 0.0;
    for (size_t k = lo; k < hi; ++k) sum += y2[k];
    out.yaw_rad[i] = DegToRad(sum / static_cast<double>(hi - lo));
  }
  return out;
}

std::optional<double> ConditionedHead::YawAt(double q) const {
  return InterpolateLinear(t, yaw_rad, q, max_gap_s);
}

std::optional<double> HeadSampler::YawAt(double q) {
  const auto b = cursor_.Find(q);
  if (!b) return std::nullopt;
  if (b->exact) return head_.yaw_rad[b->before];
  const double t0 = head_.t[b->before], t1 = head_.t[b->after];
  if (t1 - t0 > head_.max_gap_s) return std::nullopt;
  const double u = (q - t0) / (t1 - t0);
  return head_.yaw_rad[b->before] + u * (head_.yaw_rad[b->after] - head_.yaw_rad[b->before]);
}

}  // namespace heed::attention
