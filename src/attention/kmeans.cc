#include "heed/attention/kmeans.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>

#include <fmt/format.h>

namespace heed::attention {
namespace {

// Uniform double in [0, 1) from 53 random bits: the same on every platform.
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

std::vector<std::vector<double>> KMeansPlusPlus(const std::vector<std::vector<double>>& x, int k,
                                                std::mt19937_64& rng) {
  const size_t n = x.size();
  const int n_local_trials = 2 + static_cast<int>(std::log(static_cast<double>(k)));
  std::vector<std::vector<double>> centers;
  centers.push_back(x[std::min(n - 1, static_cast<size_t>(Uniform01(rng) * static_cast<double>(n)))]);
  std::vector<double> closest(n);
  double pot = 0.0;
  for (size_t i = 0; i < n; ++i) {
    closest[i] = SquaredDistance(x[i], centers[0]);
    pot += closest[i];
  }
  std::vector<double> cum(n), best_dist(n), cand_dist(n);
  for (int c = 1; c < k; ++c) {
    double acc = 0.0;
    for (size_t i = 0; i < n; ++i) cum[i] = (acc += closest[i]);
    double best_pot = std::numeric_limits<double>::infinity();
    size_t best_id = 0;
    for (int trial = 0; trial < n_local_trials; ++trial) {
      const double r = Uniform01(rng) * pot;
      size_t id = static_cast<size_t>(std::lower_bound(cum.begin(), cum.end(), r) - cum.begin());
      id = std::min(id, n - 1);
      double cand_pot = 0.0;
      for (size_t i = 0; i < n; ++i) {
        cand_dist[i] = std::min(closest[i], SquaredDistance(x[i], x[id]));
        cand_pot += cand_dist[i];
      }
      if (cand_pot < best_pot) {
        best_pot = cand_pot;
        best_id = id;
        best_dist = cand_dist;
      }
    }
    centers.push_back(x[best_id]);
    closest = best_dist;
    pot = best_pot;
  }
  return centers;
}

struct Run {
  std::vector<std::vector<double>> centers;
  std::vector<int> labels;
  double inertia = 0.0;
  int iterations = 0;
};

double Assign(const std::vector<std::vector<double>>& x, const std::vector<std::vector<double>>& c,
              std::vector<int>* labels) {
  double inertia = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    const int l = NearestCentroid(c, x[i]);
    (*labels)[i] = l;
    inertia += SquaredDistance(x[i], c[static_cast<size_t>(l)]);
  }
  return inertia;
}

Run Lloyd(const std::vector<std::vector<double>>& x, std::vector<std::vector<double>> centers,
          int max_iter) {
  const size_t n = x.size(), dim = x[0].size(), k = centers.size();
  Run run;
  std::vector<int> labels(n, -1), prev(n, -2);
  std::vector<size_t> count(k);
  Assign(x, centers, &labels);
  int it = 0;
  for (; it < max_iter; ++it) {
    // M-step.
    std::vector<std::vector<double>> sum(k, std::vector<double>(dim, 0.0));
    std::fill(count.begin(), count.end(), 0);
    for (size_t i = 0; i < n; ++i) {
      const auto l = static_cast<size_t>(labels[i]);
      ++count[l];
      for (size_t d = 0; d < dim; ++d) sum[l][d] += x[i][d];
    }
    for (size_t c = 0; c < k; ++c) {
      if (count[c] == 0) {
        // Empty cluster: move it to the point farthest from its centre (as scikit-learn).
        size_t far = 0;
        double far_d = -1.0;
        for (size_t i = 0; i < n; ++i) {
          const double d2 = SquaredDistance(x[i], centers[static_cast<size_t>(labels[i])]);
          if (d2 > far_d) {
            far_d = d2;
            far = i;
          }
        }
        centers[c] = x[far];
        continue;
      }
      for (size_t d = 0; d < dim; ++d) centers[c][d] = sum[c][d] / static_cast<double>(count[c]);
    }
    prev = labels;
    Assign(x, centers, &labels);
    if (labels == prev) {
      ++it;
      break;
    }
  }
  run.inertia = Assign(x, centers, &labels);
  run.centers = std::move(centers);
  run.labels = std::move(labels);
  run.iterations = it;
  return run;
}

}  // namespace

std::string KMeansOptions::Validate() const {
  if (k < 1) return "k must be >= 1";
  if (n_init < 1) return "n_init must be >= 1";
  if (max_iter < 1) return "max_iter must be >= 1";
  return {};
}

double SquaredDistance(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = a[i] - b[i];
    s += d * d;
  }
  return s;
}

int NearestCentroid(const std::vector<std::vector<double>>& centroids,
                    const std::vector<double>& p) {
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t c = 0; c < centroids.size(); ++c) {
    const double d = SquaredDistance(p, centroids[c]);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(c);
    }
  }
  return best;
}

Result<KMeansSummary> KMeans(const std::vector<std::vector<double>>& points,
                             const KMeansOptions& options) {
  if (const std::string e = options.Validate(); !e.empty()) return InvalidInput("k-means: " + e);
  if (points.empty()) return CannotFit("no samples to cluster");
  const size_t dim = points[0].size();
  for (const auto& p : points) {
    if (p.size() != dim) return InvalidInput("k-means: rows of different dimension");
    for (double v : p) {
      if (!std::isfinite(v)) return InvalidInput("k-means: non-finite feature");
    }
  }
  const std::set<std::vector<double>> distinct(points.begin(), points.end());
  if (distinct.size() < static_cast<size_t>(options.k)) {
    return CannotFit(fmt::format("{} distinct feature vector(s) among {} samples; need at least {}",
                                 distinct.size(), points.size(), options.k));
  }
  std::mt19937_64 rng(options.seed);
  Run best;
  best.inertia = std::numeric_limits<double>::infinity();
  for (int r = 0; r < options.n_init; ++r) {
    Run run = Lloyd(points, KMeansPlusPlus(points, options.k, rng), options.max_iter);
    if (run.inertia < best.inertia) best = std::move(run);
  }
  KMeansSummary s;
  s.dim = static_cast<int>(dim);
  s.centroids = std::move(best.centers);
  s.labels = std::move(best.labels);
  s.inertia = best.inertia;
  s.iterations = best.iterations;
  s.sizes.assign(static_cast<size_t>(options.k), 0);
  for (int l : s.labels) ++s.sizes[static_cast<size_t>(l)];
  return s;
}

}  // namespace heed::attention
