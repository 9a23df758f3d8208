#include "heed/core/time.h"

#include <algorithm>

namespace heed {

std::optional<Bracket> FindBracket(const std::vector<double>& t, double q) {
  if (t.empty() || !(q >= t.front()) || !(q <= t.back())) return std::nullopt;
  const auto it = std::lower_bound(t.begin(), t.end(), q);  // first t >= q
  const size_t after = static_cast<size_t>(it - t.begin());
  if (t[after] == q) return Bracket{after, after, true};
  return Bracket{after - 1, after, false};
}

std::optional<Bracket> SortedQueryCursor::Find(double q) {
  if (t_.empty() || !(q >= t_.front()) || !(q <= t_.back())) return std::nullopt;
  // Invariant wanted: i_ is the first index with t_[i_] >= q.
  if (i_ >= t_.size() || (i_ > 0 && t_[i_ - 1] >= q)) i_ = 0;  // query went backwards
  if (i_ + 8 < t_.size() && t_[i_ + 8] < q) {
    i_ = static_cast<size_t>(std::lower_bound(t_.begin() + static_cast<std::ptrdiff_t>(i_),
                                              t_.end(), q) - t_.begin());
  } else {
    while (t_[i_] < q) ++i_;  // terminates: q <= t_.back()
  }
  if (t_[i_] == q) return Bracket{i_, i_, true};
  return Bracket{i_ - 1, i_, false};
}

std::optional<double> InterpolateLinear(const std::vector<double>& t, const std::vector<double>& v,
                                        double q, double max_gap_s) {
  const auto b = FindBracket(t, q);
  if (!b) return std::nullopt;
  if (b->exact) return v[b->before];
  const double t0 = t[b->before], t1 = t[b->after];
  if (t1 - t0 > max_gap_s) return std::nullopt;
  const double u = (q - t0) / (t1 - t0);
  return v[b->before] + u * (v[b->after] - v[b->before]);
}

}  // namespace heed
