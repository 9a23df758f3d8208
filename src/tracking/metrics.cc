#include "heed/tracking/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace heed::tracking {

std::vector<int> MinCostAssignment(const std::vector<std::vector<double>>& cost) {
  // Jonker-Volgenant style shortest augmenting path Hungarian algorithm (1-based internals).
  const int n = static_cast<int>(cost.size());
  if (n == 0) return {};
  const int m = static_cast<int>(cost[0].size());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(m + 1, 0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, inf);
    std::vector<char> used(m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (p[j] != 0) row[p[j] - 1] = j - 1;
  }
  return row;
}

namespace {

// Minimal sum of cut-off distances^p over assignments of the smaller set into the larger.
double AssignedCost(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                    double c, double p) {
  const auto& small = a.size() <= b.size() ? a : b;
  const auto& large = a.size() <= b.size() ? b : a;
  if (small.empty()) return 0.0;
  std::vector<std::vector<double>> cost(small.size(), std::vector<double>(large.size()));
  for (size_t i = 0; i < small.size(); ++i) {
    for (size_t j = 0; j < large.size(); ++j) {
      const double d = std::min(c, (small[i] - large[j]).norm());
      cost[i][j] = std::pow(d, p);
    }
  }
  const auto assign = MinCostAssignment(cost);
  double s = 0;
  for (size_t i = 0; i < small.size(); ++i) s += cost[i][static_cast<size_t>(assign[i])];
  return s;
}

}  // namespace

double Ospa(const std::vector<Eigen::Vector2d>& x, const std::vector<Eigen::Vector2d>& y, double c,
            double p) {
  const size_t m = std::min(x.size(), y.size()), n = std::max(x.size(), y.size());
  if (n == 0) return 0.0;
  const double s = AssignedCost(x, y, c, p) + std::pow(c, p) * static_cast<double>(n - m);
  return std::pow(s / static_cast<double>(n), 1.0 / p);
}

double Gospa(const std::vector<Eigen::Vector2d>& x, const std::vector<Eigen::Vector2d>& y, double c,
             double p) {
  const size_t m = std::min(x.size(), y.size()), n = std::max(x.size(), y.size());
  // Assignments beyond the cut-off are better counted as a miss and a false target.
  double loc = 0;
  if (m > 0) {
    const auto& small = x.size() <= y.size() ? x : y;
    const auto& large = x.size() <= y.size() ? y : x;
    std::vector<std::vector<double>> cost(small.size(), std::vector<double>(large.size()));
    for (size_t i = 0; i < small.size(); ++i) {
      for (size_t j = 0; j < large.size(); ++j) {
        cost[i][j] = std::pow(std::min(c, (small[i] - large[j]).norm()), p);
      }
    }
    const auto a = MinCostAssignment(cost);
    size_t unassigned = n - m;
    for (size_t i = 0; i < small.size(); ++i) {
      const double d = cost[i][static_cast<size_t>(a[i])];
      if (d >= std::pow(c, p)) {
        unassigned += 2;  // counted as a miss and a false target
      } else {
        loc += d;
      }
    }
    return std::pow(loc + std::pow(c, p) / 2.0 * static_cast<double>(unassigned), 1.0 / p);
  }
  return std::pow(std::pow(c, p) / 2.0 * static_cast<double>(n), 1.0 / p);
}

void IdSwitchCounter::Add(const std::vector<int64_t>& truth_ids,
                          const std::vector<Eigen::Vector2d>& truth,
                          const std::vector<uint64_t>& labels,
                          const std::vector<Eigen::Vector2d>& estimates) {
  if (truth.empty() || estimates.empty()) return;
  const bool rows_truth = truth.size() <= estimates.size();
  const auto& small = rows_truth ? truth : estimates;
  const auto& large = rows_truth ? estimates : truth;
  std::vector<std::vector<double>> cost(small.size(), std::vector<double>(large.size()));
  for (size_t i = 0; i < small.size(); ++i) {
    for (size_t j = 0; j < large.size(); ++j) cost[i][j] = std::min(gate_, (small[i] - large[j]).norm());
  }
  const auto a = MinCostAssignment(cost);
  for (size_t i = 0; i < small.size(); ++i) {
    const size_t j = static_cast<size_t>(a[i]);
    if (cost[i][j] >= gate_) continue;
    const size_t ti = rows_truth ? i : j, ei = rows_truth ? j : i;
    const auto it = last_.find(truth_ids[ti]);
    if (it != last_.end() && it->second != labels[ei]) ++switches_;
    last_[truth_ids[ti]] = labels[ei];
  }
}

}  // namespace heed::tracking
