// heed_kmeans: runs heed's K-Means (docs/method.md M8) on a CSV of features and prints the result
// as JSON, for comparison against scikit-learn (tools/check_kmeans_sklearn.py).
//   heed_kmeans FEATURES.csv [--seed N] [--k K]
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "heed/attention/kmeans.h"
#include "heed/core/csv.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    fmt::print(stderr, "usage: heed_kmeans FEATURES.csv [--seed N] [--k K]\n");
    return 2;
  }
  heed::attention::KMeansOptions o;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--seed") == 0) o.seed = std::strtoull(argv[i + 1], nullptr, 10);
    if (std::strcmp(argv[i], "--k") == 0) o.k = std::atoi(argv[i + 1]);
  }
  auto r = heed::CsvReader::Open(argv[1]);
  if (!r) {
    fmt::print(stderr, "heed_kmeans: {}\n", r.status().message());
    return 2;
  }
  std::vector<std::vector<double>> x;
  const size_t dim = (*r)->header().size();
  while ((*r)->Next()) {
    std::vector<double> row(dim);
    for (size_t c = 0; c < dim; ++c) {
      auto v = (*r)->Double(static_cast<int>(c));
      if (!v) {
        fmt::print(stderr, "heed_kmeans: {}\n", v.status().message());
        return 2;
      }
      row[c] = *v;
    }
    x.push_back(std::move(row));
  }
  auto km = heed::attention::KMeans(x, o);
  if (!km) {
    fmt::print(stderr, "heed_kmeans: {}\n", km.status().message());
    return 3;
  }
  nlohmann::json j = {{"labels", km->labels},
                      {"centroids", km->centroids},
                      {"inertia", km->inertia},
                      {"iterations", km->iterations}};
  fmt::print("{}\n", j.dump());
  return 0;
}
