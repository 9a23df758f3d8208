// Time (docs/method.md M1): seconds as float64 on a clock shared by all files of a drive.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

namespace heed {

// Index pair bracketing a query time in a sorted time vector.
struct Bracket {
  size_t before = 0;  // last index with t[before] <= q
  size_t after = 0;   // first index with t[after] >= q
  bool exact = false; // t[before] == q (then before == after)
};

// Finds the samples at or before and at or after `q` in strictly increasing `t`.
// Returns nullopt when q lies outside [t.front(), t.back()].
std::optional<Bracket> FindBracket(const std::vector<double>& t, double q);

// Linear interpolation of `v` at `q` over strictly increasing `t`; nullopt outside the range
// or when the bracketing samples are more than `max_gap_s` apart (exact hits always succeed).
std::optional<double> InterpolateLinear(const std::vector<double>& t, const std::vector<double>& v,
                                        double q, double max_gap_s);

// A cursor for many queries in non-decreasing order: amortised O(1) per query.
class SortedQueryCursor {
 public:
  explicit SortedQueryCursor(const std::vector<double>& t) : t_(t) {}
  std::optional<Bracket> Find(double q);

 private:
  const std::vector<double>& t_;
  size_t i_ = 0;
};

}  // namespace heed
