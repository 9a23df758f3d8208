#include "heed/tracking/metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace heed::tracking {
namespace {

using P = Eigen::Vector2d;

TEST(TrackingMetricsTest, AssignmentIsOptimal) {
  // Brute force over permutations agrees with the Hungarian algorithm.
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0, 10);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 5), m = n + static_cast<int>(rng() % 3);
    std::vector<std::vector<double>> c(n, std::vector<double>(m));
    for (auto& row : c) {
      for (auto& v : row) v = u(rng);
    }
    const auto a = MinCostAssignment(c);
    double got = 0;
    for (int i = 0; i < n; ++i) got += c[i][a[i]];
    std::vector<int> cols(m);
    for (int j = 0; j < m; ++j) cols[j] = j;
    double best = 1e300;
    do {
      double s = 0;
      for (int i = 0; i < n; ++i) s += c[i][cols[i]];
      best = std::min(best, s);
    } while (std::next_permutation(cols.begin(), cols.end()));
    EXPECT_NEAR(got, best, 1e-9);
  }
}

TEST(TrackingMetricsTest, OspaKnownValues) {
  EXPECT_EQ(Ospa({}, {}, 100, 1), 0.0);
  EXPECT_DOUBLE_EQ(Ospa({P(0, 0)}, {}, 100, 1), 100.0);               // all cardinality
  EXPECT_DOUBLE_EQ(Ospa({P(0, 0)}, {P(3, 4)}, 100, 1), 5.0);          // all localisation
  EXPECT_DOUBLE_EQ(Ospa({P(0, 0)}, {P(300, 0)}, 100, 1), 100.0);      // cut off
  // Two truths, one estimate 5 m from one of them: (5 + 100) / 2.
  EXPECT_DOUBLE_EQ(Ospa({P(0, 0), P(50, 50)}, {P(3, 4)}, 100, 1), 52.5);
  // Order 2: sqrt((25 + 100^2) / 2).
  EXPECT_NEAR(Ospa({P(0, 0), P(50, 50)}, {P(3, 4)}, 100, 2), std::sqrt((25.0 + 1e4) / 2), 1e-9);
  // Symmetric.
  EXPECT_DOUBLE_EQ(Ospa({P(3, 4)}, {P(0, 0), P(50, 50)}, 100, 1), 52.5);
}

TEST(TrackingMetricsTest, GospaKnownValues) {
  EXPECT_DOUBLE_EQ(Gospa({P(0, 0)}, {P(3, 4)}, 100, 1), 5.0);
  EXPECT_DOUBLE_EQ(Gospa({P(0, 0)}, {}, 100, 1), 50.0);                 // one miss: c/2
  EXPECT_DOUBLE_EQ(Gospa({P(0, 0), P(50, 50)}, {P(3, 4)}, 100, 1), 55.0);
  EXPECT_DOUBLE_EQ(Gospa({P(0, 0)}, {P(500, 0)}, 100, 1), 100.0);       // a miss and a false one
}

TEST(TrackingMetricsTest, IdentitySwitches) {
  IdSwitchCounter c(5.0);
  c.Add({1, 2}, {P(0, 0), P(10, 0)}, {7, 8}, {P(0.1, 0), P(10.1, 0)});
  c.Add({1, 2}, {P(1, 0), P(11, 0)}, {7, 8}, {P(1.1, 0), P(11.1, 0)});
  EXPECT_EQ(c.switches(), 0u);
  c.Add({1, 2}, {P(2, 0), P(12, 0)}, {8, 7}, {P(2.1, 0), P(12.1, 0)});  // labels swapped
  EXPECT_EQ(c.switches(), 2u);
}

}  // namespace
}  // namespace heed::tracking
