// GM-PHD per-scan cost as the mixture and the measurement set grow: one predict + update +
// reduce on a mixture of N components spread over the Vo-Ma region with M measurements (about
// one per target, the rest uniform clutter), Vo-Ma's parameters otherwise.
#include <benchmark/benchmark.h>

#include <random>

#include "heed/tracking/gmphd.h"

namespace {

using namespace heed::tracking;  // NOLINT(google-build-using-namespace)

void BM_GmPhdScan(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), m = static_cast<int>(state.range(1));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1000, 1000);
  Mixture mix;
  for (int i = 0; i < n; ++i) {
    Gaussian g;
    g.w = 0.5;
    g.m << u(rng), u(rng), 0, 0;
    g.P = Mat4::Identity() * 100.0;
    g.label = static_cast<uint64_t>(i);
    mix.push_back(g);
  }
  std::vector<Vec2> z;
  for (int i = 0; i < m; ++i) {
    z.emplace_back(i < n ? Vec2(mix[static_cast<size_t>(i)].m.head<2>() + Vec2(3, -2))
                         : Vec2(u(rng), u(rng)));
  }
  const ConstantVelocity motion(5.0);
  UpdaterOptions up;
  up.p_detect = 0.98;
  up.clutter_intensity = 12.5e-6;
  up.min_weight = 1e-5;
  ReducerOptions red;
  red.prune_threshold = 1e-5;
  uint64_t next = 1000000;
  for (auto _ : state) {
    const Mixture p = Predict(mix, motion, 1.0, 0.99, SpawnModel{}, &next);
    const Mixture upd = Update(p, z, up);
    benchmark::DoNotOptimize(Reduce(upd, red));
  }
  state.counters["pairs"] = static_cast<double>(n) * m;
}
BENCHMARK(BM_GmPhdScan)->ArgsProduct({{10, 40, 160}, {10, 50, 200}})->Unit(benchmark::kMicrosecond);

}  // namespace
