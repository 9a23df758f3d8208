// K-Means as docs/method.md M8 fixes it: k-means++ seeding (scikit-learn's greedy variant with
// 2 + floor(ln k) local trials), n_init restarts keeping the lowest inertia, Lloyd iterations.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "heed/core/status.h"

namespace heed::attention {

struct KMeansOptions {
  int k = 2;
  int n_init = 10;
  int max_iter = 300;
  uint64_t seed = 0;
  std::string Validate() const;
};

struct KMeansSummary {
  int dim = 0;
  std::vector<std::vector<double>> centroids;  // k rows
  std::vector<int> labels;                     // per sample, index of the nearest centroid
  std::vector<size_t> sizes;                   // samples per cluster
  double inertia = 0.0;                        // sum of squared distances to the centroids
  int iterations = 0;                          // Lloyd iterations of the kept run
};

// `points` are rows of equal dimension. Fails (kCannotFit) with fewer than k distinct rows.
Result<KMeansSummary> KMeans(const std::vector<std::vector<double>>& points,
                             const KMeansOptions& options);

// Index of the nearest centroid (ties go to the lower index).
int NearestCentroid(const std::vector<std::vector<double>>& centroids, const std::vector<double>& p);
double SquaredDistance(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace heed::attention
