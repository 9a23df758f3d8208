#include "heed/attention/kmeans.h"

#include <gtest/gtest.h>

#include <random>

namespace heed::attention {
namespace {

std::vector<std::vector<double>> Blobs(uint64_t seed, int n_each) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.05);
  std::vector<std::vector<double>> x;
  for (int i = 0; i < n_each; ++i) x.push_back({0.2 + g(rng), 0.1 + g(rng)});
  for (int i = 0; i < n_each; ++i) x.push_back({0.7 + g(rng), 0.4 + g(rng)});
  return x;
}

TEST(KMeansTest, SeparatesTwoBlobs) {
  const auto x = Blobs(3, 20);
  auto r = KMeans(x, KMeansOptions{});
  ASSERT_TRUE(r) << r.status().message();
  const int a = r->labels[0];
  for (int i = 0; i < 20; ++i) EXPECT_EQ(r->labels[static_cast<size_t>(i)], a);
  for (int i = 20; i < 40; ++i) EXPECT_NE(r->labels[static_cast<size_t>(i)], a);
  EXPECT_NEAR(r->centroids[static_cast<size_t>(a)][0], 0.2, 0.05);
  EXPECT_NEAR(r->centroids[static_cast<size_t>(1 - a)][1], 0.4, 0.05);
  EXPECT_EQ(r->sizes[0] + r->sizes[1], 40u);
  // Inertia is the sum of squared distances to the assigned centroids.
  double inertia = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    inertia += SquaredDistance(x[i], r->centroids[static_cast<size_t>(r->labels[i])]);
  }
  EXPECT_NEAR(r->inertia, inertia, 1e-12);
}

TEST(KMeansTest, DeterministicPerSeed) {
  const auto x = Blobs(9, 15);
  KMeansOptions o;
  o.seed = 42;
  auto a = KMeans(x, o);
  auto b = KMeans(x, o);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->labels, b->labels);
  EXPECT_EQ(a->centroids, b->centroids);
}

TEST(KMeansTest, OneDimensional) {
  auto r = KMeans({{1.0}, {0.98}, {0.99}, {0.6}, {0.55}, {1.0}}, KMeansOptions{});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->labels[0], r->labels[1]);
  EXPECT_NE(r->labels[0], r->labels[3]);
  EXPECT_EQ(r->labels[3], r->labels[4]);
}

TEST(KMeansTest, DuplicatesStillSplitWithTwoDistinctRows) {
  auto r = KMeans({{0, 0}, {0, 0}, {0, 0}, {1, 1}}, KMeansOptions{});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->inertia, 0.0);
  EXPECT_NE(r->labels[0], r->labels[3]);
}

TEST(KMeansTest, Badarg) {
  auto one = KMeans({{0.5, 0.5}, {0.5, 0.5}}, KMeansOptions{});
  ASSERT_FALSE(one);
  EXPECT_EQ(one.status().code(), ErrorCode::kCannotFit);
  EXPECT_NE(one.status().message().find("1 distinct feature vector(s) among 2 samples"),
            std::string::npos);
  EXPECT_FALSE(KMeans({}, KMeansOptions{}));
  EXPECT_FALSE(KMeans({{1.0}, {1.0, 2.0}}, KMeansOptions{}));
  EXPECT_FALSE(KMeans({{1.0}, {std::nan("")}}, KMeansOptions{}));
  KMeansOptions bad;
  bad.n_init = 0;
  EXPECT_FALSE(KMeans({{1.0}, {2.0}}, bad));
}

}  // namespace
}  // namespace heed::attention
