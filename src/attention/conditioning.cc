#include "heed/attention/conditioning.h"

#include <algorithm>
#include <cmath>
#include <future>
#include <limits>

#include <fmt/format.h>

#include "heed/core/angles.h"

namespace heed::attention {
namespace {

// Number of elements < v (lower_bound's index) and <= v (upper_bound's), without branches.
size_t CountBelow(const std::vector<double>& v, double x) {
  const double* d = v.data();
  const size_t n = v.size();
  long long c = 0;  // a signed counter lets the compiler vectorise the compare-and-add
  for (size_t i = 0; i < n; ++i) c += d[i] < x;
  return static_cast<size_t>(c);
}
size_t CountAtMost(const std::vector<double>& v, double x) {
  const double* d = v.data();
  const size_t n = v.size();
  long long c = 0;
  for (size_t i = 0; i < n; ++i) c += d[i] <= x;
  return static_cast<size_t>(c);
}

// Median of a sorted range (numpy's: the mean of the two middle values for even sizes).
double SortedMedian(const std::vector<double>& v) {
  const size_t n = v.size(), mid = n / 2;
  return n % 2 == 1 ? v[mid] : 0.5 * (v[mid - 1] + v[mid]);
}

// Median of |v_j - m| over sorted v. Left of m the deviations m - v[p-1-j] and right of it
// v[p+j] - m are each increasing, so the k-th smallest deviation is found by a binary search
// over how many come from the left (selection in two sorted arrays), O(log n).
double SortedMedianAbsDeviation(const std::vector<double>& v, double m) {
  const size_t n = v.size();
  const size_t p = static_cast<size_t>(std::lower_bound(v.begin(), v.end(), m) - v.begin());
  const size_t na = p, nb = n - p;
  constexpr double kNone = -std::numeric_limits<double>::infinity();
  auto a = [&](size_t j) { return m - v[p - 1 - j]; };  // j-th smallest on the left
  auto b = [&](size_t j) { return v[p + j] - m; };      // j-th smallest on the right
  const size_t take = n / 2 + 1;  // elements up to and including rank n/2
  size_t lo = take > nb ? take - nb : 0, hi = std::min(take, na);
  while (lo < hi) {  // find the number `ka` taken from the left
    const size_t ka = (lo + hi) / 2;
    const size_t kb = take - ka;
    // Too few from the left when the next left element is smaller than the last right one.
    if (kb > 0 && ka < na && a(ka) < b(kb - 1)) {
      lo = ka + 1;
    } else {
      hi = ka;
    }
  }
  const size_t ka = lo, kb = take - lo;
  const double la = ka > 0 ? a(ka - 1) : kNone, lb = kb > 0 ? b(kb - 1) : kNone;
  const double kth = std::max(la, lb);
  if (n % 2 == 1) return kth;
  // The element of rank n/2 - 1: the second largest of the taken ones.
  double second = kNone;
  if (la >= lb) {
    second = std::max(ka > 1 ? a(ka - 2) : kNone, lb);
  } else {
    second = std::max(la, kb > 1 ? b(kb - 2) : kNone);
  }
  return 0.5 * (second + kth);
}

// Hampel decisions for samples [begin, end) of the step-1 series (t, y). The window [lo, hi)
// slides forward and is kept as a sorted array: O(window) per sample, no re-sort.
void HampelRange(const std::vector<double>& t, const std::vector<double>& y, size_t begin,
                 size_t end, const HeadConditioningOptions& o, std::vector<char>* keep) {
  const size_t n = t.size();
  size_t lo = begin, hi = begin;
  while (lo > 0 && t[begin] - t[lo - 1] <= o.hampel_half_window_s) --lo;
  std::vector<double> sorted(y.begin() + static_cast<long>(lo), y.begin() + static_cast<long>(hi));
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = begin; i < end; ++i) {
    // Positions by branch-free counting: windows are small (~31 at 30 Hz), and a binary
    // search's mispredicted branches cost more than a vectorised pass.
    while (t[i] - t[lo] > o.hampel_half_window_s) {
      sorted.erase(sorted.begin() + static_cast<long>(CountBelow(sorted, y[lo])));
      ++lo;
    }
    while (hi < n && (hi <= i || t[hi] - t[i] <= o.hampel_half_window_s)) {
      sorted.insert(sorted.begin() + static_cast<long>(CountAtMost(sorted, y[hi])), y[hi]);
      ++hi;
    }
    if (sorted.size() < static_cast<size_t>(o.hampel_min_samples)) continue;
    const double m = SortedMedian(sorted);
    const double dev = std::abs(y[i] - m);
    // Most samples lie within the threshold floor of the median: no need for the MAD then.
    if (!(dev > o.hampel_min_threshold_deg)) continue;
    const double s = 1.4826 * SortedMedianAbsDeviation(sorted, m);
    if (dev > std::max(o.hampel_n_sigma * s, o.hampel_min_threshold_deg)) (*keep)[i] = 0;
  }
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

bool KeptByStep1(const HeadSample& h, const HeadConditioningOptions& o) {
  return std::isfinite(h.yaw_deg) && h.confidence >= o.min_confidence;
}

ConditionedHead ConditionHeadYaw(const std::vector<HeadSample>& head,
                                 const HeadConditioningOptions& o) {
  // Step 1: finite yaw with enough confidence.
  std::vector<double> t, y;
  t.reserve(head.size());
  y.reserve(head.size());
  for (const HeadSample& h : head) {
    if (KeptByStep1(h, o)) {
      t.push_back(h.t);
      y.push_back(h.yaw_deg);
    }
  }
  return ConditionStep1Samples(std::move(t), std::move(y), head.size(), o);
}

ConditionedHead ConditionStep1Samples(std::vector<double> t, std::vector<double> y,
                                      size_t n_input, const HeadConditioningOptions& o) {
  ConditionedHead out;
  out.n_input = n_input;
  out.max_gap_s = o.max_gap_s;
  out.n_invalid = n_input - t.size();
  const size_t n = t.size();
  // Step 2: Hampel filter. Every decision depends on the step-1 samples only, so long series
  // are split into two halves decided on two threads.
  std::vector<char> keep(n, 1);
  if (n >= 20000) {
    auto second = std::async(std::launch::async, [&] { HampelRange(t, y, n / 2, n, o, &keep); });
    HampelRange(t, y, 0, n / 2, o, &keep);
    second.get();
  } else {
    HampelRange(t, y, 0, n, o, &keep);
  }
  // Drop the outliers in place (no second copy of the series).
  size_t lo = 0, hi = 0;
  size_t m = 0;
  for (size_t i = 0; i < n; ++i) {
    if (keep[i] != 0) {
      t[m] = t[i];
      y[m] = y[i];
      ++m;
    }
  }
  t.resize(m);
  y.resize(m);
  out.n_outliers = n - m;
  // Step 3: centred moving average over the survivors.
  out.yaw_rad.resize(m);
  lo = 0;
  hi = 0;
  for (size_t i = 0; i < m; ++i) {
    while (t[i] - t[lo] > o.smoothing_half_window_s) ++lo;
    if (hi < i + 1) hi = i + 1;
    while (hi < m && t[hi] - t[i] <= o.smoothing_half_window_s) ++hi;
    double sum = 0.0;
    for (size_t k = lo; k < hi; ++k) sum += y[k];
    out.yaw_rad[i] = DegToRad(sum / static_cast<double>(hi - lo));
  }
  out.t = std::move(t);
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
