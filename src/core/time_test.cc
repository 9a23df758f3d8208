#include "heed/core/time.h"

#include <gtest/gtest.h>

#include <random>

namespace heed {
namespace {

TEST(TimeTest, FindBracket) {
  const std::vector<double> t = {0.0, 1.0, 2.0, 4.0};
  EXPECT_FALSE(FindBracket(t, -0.1));
  EXPECT_FALSE(FindBracket(t, 4.1));
  auto b = FindBracket(t, 1.0);
  ASSERT_TRUE(b);
  EXPECT_TRUE(b->exact);
  EXPECT_EQ(b->before, 1u);
  b = FindBracket(t, 3.0);
  ASSERT_TRUE(b);
  EXPECT_FALSE(b->exact);
  EXPECT_EQ(b->before, 2u);
  EXPECT_EQ(b->after, 3u);
  EXPECT_FALSE(FindBracket({}, 0.0));
}

TEST(TimeTest, InterpolationRespectsGaps) {
  const std::vector<double> t = {0.0, 0.5, 2.0};
  const std::vector<double> v = {0.0, 10.0, 40.0};
  EXPECT_DOUBLE_EQ(*InterpolateLinear(t, v, 0.25, 0.5), 5.0);
  EXPECT_DOUBLE_EQ(*InterpolateLinear(t, v, 0.5, 0.5), 10.0);  // exact hit
  EXPECT_FALSE(InterpolateLinear(t, v, 1.0, 0.5));             // 1.5 s gap: no data
  EXPECT_DOUBLE_EQ(*InterpolateLinear(t, v, 2.0, 0.5), 40.0);  // exact hit needs no partner
  EXPECT_FALSE(InterpolateLinear(t, v, 2.5, 0.5));             // no extrapolation
}

TEST(TimeTest, CursorAgreesWithBinarySearch) {
  std::mt19937_64 rng(5);
  std::vector<double> t;
  double x = 0.0;
  for (int i = 0; i < 500; ++i) t.push_back(x += std::uniform_real_distribution<>(0.01, 1.0)(rng));
  SortedQueryCursor c(t);
  std::vector<double> queries;
  for (int i = 0; i < 2000; ++i) queries.push_back(std::uniform_real_distribution<>(-1, x + 1)(rng));
  std::sort(queries.begin(), queries.begin() + 1500);  // mostly sorted, then random jumps
  queries.push_back(t[10]);
  queries.push_back(t[10]);
  for (double q : queries) {
    const auto a = FindBracket(t, q);
    const auto b = c.Find(q);
    ASSERT_EQ(a.has_value(), b.has_value()) << q;
    if (a) {
      EXPECT_EQ(a->before, b->before);
      EXPECT_EQ(a->after, b->after);
      EXPECT_EQ(a->exact, b->exact);
    }
  }
}

}  // namespace
}  // namespace heed
