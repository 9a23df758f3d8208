#include "heed/tracking/vo_ma.h"

#include <chrono>
#include <random>

#include "heed/tracking/metrics.h"

namespace heed::tracking {
namespace {

constexpr int kScans = 100;
constexpr double kRegion = 1000.0;

struct Truth {
  int born, died;  // scans [born, died)
  Vec4 x0;         // state at `born`
};

std::vector<Truth> Targets() {
  // Target 1 and 2 from the start; at k = 66 (scan index 65) a third spawns from target 1.
  const Vec4 t1(250, 250, 2.5, -11.5), t2(-250, -250, 11.5, -2.5);
  const Vec4 t1_at_65 = t1 + Vec4(t1(2), t1(3), 0, 0) * 65.0;
  return {{0, kScans, t1}, {0, kScans, t2}, {65, kScans, Vec4(t1_at_65(0), t1_at_65(1), -20, 4)}};
}

}  // namespace

std::string VoMaOptions::Validate() const {
  if (runs < 1) return "runs must be >= 1";
  if (!(ospa_c > 0 && ospa_p >= 1)) return "ospa cut-off must be > 0 and order >= 1";
  return {};
}

GmPhdOptions VoMaFilterOptions() {
  GmPhdOptions o;
  o.p_survival = 0.99;
  o.spawn.weight = 0.05;
  o.spawn.F = Mat4::Identity();
  o.spawn.offset = Vec4::Zero();
  o.spawn.Q = Vec4(100, 100, 400, 400).asDiagonal();
  o.update.p_detect = 0.98;
  o.update.R = Mat2::Identity() * 100.0;
  o.update.clutter_intensity = 50.0 / (2 * kRegion * 2 * kRegion);
  o.reduce.prune_threshold = 1e-5;
  o.reduce.merge_threshold = 4.0;
  o.reduce.max_components = 100;
  o.extract.weight_threshold = 0.5;
  return o;
}

Mixture VoMaBirth() {
  Mixture b(2);
  b[0].w = b[1].w = 0.1;
  b[0].m << 250, 250, 0, 0;
  b[1].m << -250, -250, 0, 0;
  b[0].P = b[1].P = Vec4(100, 100, 25, 25).asDiagonal();
  return b;
}

VoMaSummary RunVoMa(const VoMaOptions& options) {
  const auto targets = Targets();
  VoMaSummary s;
  s.truth_cardinality.assign(kScans, 0);
  s.mean_cardinality.assign(kScans, 0.0);
  s.mean_ospa.assign(kScans, 0.0);
  std::vector<std::vector<Eigen::Vector2d>> truth(kScans);
  for (int k = 0; k < kScans; ++k) {
    for (const Truth& t : targets) {
      if (k < t.born || k >= t.died) continue;
      const double dt = k - t.born;
      truth[static_cast<size_t>(k)].emplace_back(t.x0(0) + t.x0(2) * dt, t.x0(1) + t.x0(3) * dt);
    }
    s.truth_cardinality[static_cast<size_t>(k)] = static_cast<int>(truth[static_cast<size_t>(k)].size());
  }
  const GmPhdOptions fo = VoMaFilterOptions();
  auto motion = std::make_shared<ConstantVelocity>(5.0);
  auto birth = std::make_shared<FixedBirth>(VoMaBirth());
  double filter_s = 0.0;
  for (int run = 0; run < options.runs; ++run) {
    std::mt19937_64 rng(options.seed * 7919 + static_cast<uint64_t>(run));
    std::normal_distribution<double> noise(0.0, 10.0);
    std::uniform_real_distribution<double> uni(-kRegion, kRegion), u01(0, 1);
    std::poisson_distribution<int> clutter(50.0);
    GmPhdFilter filter(fo, motion, birth);
    for (int k = 0; k < kScans; ++k) {
      std::vector<Vec2> z;
      for (const auto& x : truth[static_cast<size_t>(k)]) {
        if (u01(rng) < fo.update.p_detect) z.emplace_back(x.x() + noise(rng), x.y() + noise(rng));
      }
      for (int c = clutter(rng); c > 0; --c) z.emplace_back(uni(rng), uni(rng));
      const auto t0 = std::chrono::steady_clock::now();
      const StepSummary st = filter.Step(z, 1.0);
      filter_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::vector<Eigen::Vector2d> est;
      for (const auto& x : st.states) est.emplace_back(x.m(0), x.m(1));
      const double ospa = Ospa(truth[static_cast<size_t>(k)], est, options.ospa_c, options.ospa_p);
      s.mean_ospa[static_cast<size_t>(k)] += ospa / options.runs;
      s.mean_cardinality[static_cast<size_t>(k)] += static_cast<double>(est.size()) / options.runs;
      s.mean_ospa_m += ospa;
      s.mean_abs_cardinality_error +=
          std::abs(static_cast<double>(est.size()) - static_cast<double>(truth[static_cast<size_t>(k)].size()));
    }
  }
  const double n = static_cast<double>(options.runs) * kScans;
  s.mean_ospa_m /= n;
  s.mean_abs_cardinality_error /= n;
  s.seconds_per_scan = filter_s / n;
  return s;
}

}  // namespace heed::tracking
