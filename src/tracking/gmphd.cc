#include "heed/tracking/gmphd.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

namespace heed::tracking {

Mat4 ConstantVelocity::F(double dt) const {
  Mat4 f = Mat4::Identity();
  f(0, 2) = dt;
  f(1, 3) = dt;
  return f;
}

Mat4 ConstantVelocity::Q(double dt) const {
  const double q = sigma_a_ * sigma_a_;
  const double a = dt * dt * dt * dt / 4, b = dt * dt * dt / 2, c = dt * dt;
  Mat4 m = Mat4::Zero();
  m(0, 0) = m(1, 1) = a;
  m(0, 2) = m(2, 0) = m(1, 3) = m(3, 1) = b;
  m(2, 2) = m(3, 3) = c;
  return q * m;
}

Mixture AdaptiveBirth::Birth(const std::vector<Vec2>& previous) const {
  Mixture out;
  for (const Vec2& z : previous) {
    Gaussian g;
    g.w = weight_;
    g.m << z.x(), z.y(), 0.0, 0.0;
    g.P = Vec4(pos_sd_ * pos_sd_, pos_sd_ * pos_sd_, vel_sd_ * vel_sd_, vel_sd_ * vel_sd_)
              .asDiagonal();
    out.push_back(g);
  }
  return out;
}

std::string GmPhdOptions::Validate() const {
  if (!(p_survival > 0 && p_survival <= 1)) return "p_survival must be in (0, 1]";
  if (!(update.p_detect > 0 && update.p_detect < 1)) return "p_detect must be in (0, 1)";
  if (!(update.clutter_intensity >= 0)) return "clutter_intensity must be >= 0";
  if (!(reduce.prune_threshold >= 0 && reduce.merge_threshold >= 0)) return "reducer thresholds";
  if (reduce.max_components < 1) return "max_components must be >= 1";
  return {};
}

Mixture Predict(const Mixture& mix, const MotionModel& motion, double dt, double p_survival,
                const SpawnModel& spawn, uint64_t* next_label) {
  Mixture out;
  out.reserve(mix.size() * (spawn.weight > 0 ? 2 : 1));
  const Mat4 F = motion.F(dt), Q = motion.Q(dt);
  for (const Gaussian& g : mix) {
    Gaussian p;
    p.w = p_survival * g.w;
    p.m = F * g.m;
    p.P = F * g.P * F.transpose() + Q;
    p.label = g.label;
    out.push_back(p);
  }
  if (spawn.weight > 0) {
    for (const Gaussian& g : mix) {
      Gaussian s;
      s.w = spawn.weight * g.w;
      s.m = spawn.F * g.m + spawn.offset;
      s.P = spawn.F * g.P * spawn.F.transpose() + spawn.Q;
      s.label = (*next_label)++;  // a spawned target is a new one
      out.push_back(s);
    }
  }
  return out;
}

Mixture Update(const Mixture& predicted, const std::vector<Vec2>& z, const UpdaterOptions& o) {
  Mixture out;
  // Most detection components fall below min_weight: reserve for a few per measurement, not for
  // every pair (a block that large would be mapped and zeroed by the allocator every scan).
  out.reserve(predicted.size() + (o.min_weight > 0 ? 4 * z.size() : predicted.size() * z.size()));
  // Missed detections.
  for (Gaussian g : predicted) {
    g.w *= 1.0 - o.p_detect;
    out.push_back(g);
  }
  struct Pre {
    Eigen::Matrix<double, 4, 2> K;
    Mat4 P;
  };
  // The weight loop runs over every (component, measurement) pair: its inputs are kept as
  // plain arrays (structure of arrays) so that it is a few multiply-adds and one exp.
  const size_t n = predicted.size();
  std::vector<Pre> pre(n);
  std::vector<double> ex(n), ey(n), ia(n), ib(n), ic(n), coef(n), cut(n);
  for (size_t j = 0; j < n; ++j) {
    const Gaussian& g = predicted[j];
    const Mat2 S = g.P.topLeftCorner<2, 2>() + o.R;
    const Mat2 S_inv = S.inverse();
    ex[j] = g.m(0);
    ey[j] = g.m(1);
    ia[j] = S_inv(0, 0);
    ib[j] = S_inv(0, 1) + S_inv(1, 0);
    ic[j] = S_inv(1, 1);
    coef[j] = o.p_detect * g.w / (2.0 * std::numbers::pi * std::sqrt(S.determinant()));
    // Beyond this Mahalanobis distance the pair's weight is below 1e-17 of the clutter
    // intensity, i.e. below the rounding of the normaliser: it is 0 without calling exp.
    cut[j] = o.clutter_intensity > 0 && coef[j] > 0
                 ? std::min(1400.0, 2.0 * (std::log(coef[j] / o.clutter_intensity) + 39.2))
                 : 1400.0;
    pre[j].K = g.P.leftCols<2>() * S_inv;
    pre[j].P = g.P - pre[j].K * g.P.topRows<2>();
  }
  const double gate2 =
      o.gate_sigma > 0 ? o.gate_sigma * o.gate_sigma : std::numeric_limits<double>::infinity();
  std::vector<double> w(n);
  for (const Vec2& zk : z) {
    // Weights first; only components that survive normalisation above min_weight are built.
    // Gated pairs get -1; pairs beyond cut[j] are 0 (exp(-0.5 * m2) also underflows to 0
    // beyond m2 ~ 1490, and libm's underflow path is slow).
    double sum = 0.0;
    for (size_t j = 0; j < n; ++j) {
      const double dx = zk.x() - ex[j], dy = zk.y() - ey[j];
      const double m2 = ia[j] * dx * dx + ib[j] * dx * dy + ic[j] * dy * dy;
      const double v = m2 > gate2 ? -1.0 : m2 > cut[j] ? 0.0 : coef[j] * std::exp(-0.5 * m2);
      w[j] = v;
      sum += v > 0 ? v : 0.0;
    }
    const double denom = o.clutter_intensity + sum;
    if (!(denom > 0)) continue;
    for (size_t j = 0; j < n; ++j) {
      if (w[j] < 0) continue;
      const double wn = w[j] / denom;
      if (o.min_weight > 0 && !(wn > o.min_weight)) continue;
      const Vec2 d(zk.x() - ex[j], zk.y() - ey[j]);
      out.push_back(Gaussian{wn, predicted[j].m + pre[j].K * d, pre[j].P, predicted[j].label});
    }
  }
  return out;
}

Mixture Reduce(const Mixture& mix, const ReducerOptions& o) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < mix.size(); ++i) {
    if (mix[i].w > o.prune_threshold) idx.push_back(i);
  }
  // Merge, heaviest first: everything within U of it joins it (it keeps its label).
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return mix[a].w > mix[b].w; });
  std::vector<char> used(mix.size(), 0);
  Mixture out;
  for (size_t a : idx) {
    if (used[a]) continue;
    const Gaussian& top = mix[a];
    const Mat4 P_inv = top.P.inverse();
    std::vector<size_t> group;
    for (size_t b : idx) {
      if (used[b]) continue;
      const Vec4 d = mix[b].m - top.m;
      if (d.dot(P_inv * d) <= o.merge_threshold) group.push_back(b);
    }
    Gaussian g;
    g.label = top.label;
    for (size_t b : group) {
      used[b] = 1;
      g.w += mix[b].w;
    }
    Vec4 m = Vec4::Zero();
    for (size_t b : group) m += mix[b].w * mix[b].m;
    g.m = m / g.w;
    Mat4 P = Mat4::Zero();
    for (size_t b : group) {
      const Vec4 d = g.m - mix[b].m;
      P += mix[b].w * (mix[b].P + d * d.transpose());
    }
    g.P = P / g.w;
    out.push_back(g);
  }
  if (out.size() > o.max_components) {
    std::partial_sort(out.begin(), out.begin() + static_cast<long>(o.max_components), out.end(),
                      [](const Gaussian& a, const Gaussian& b) { return a.w > b.w; });
    out.resize(o.max_components);
  }
  return out;
}

std::vector<TrackState> Extract(Mixture* mix, const ExtractorOptions& o, uint64_t* next_label) {
  std::vector<Gaussian*> strong;
  for (Gaussian& g : *mix) {
    if (g.w >= o.weight_threshold) strong.push_back(&g);
  }
  std::sort(strong.begin(), strong.end(),
            [](const Gaussian* a, const Gaussian* b) { return a->w > b->w; });
  std::vector<TrackState> out;
  std::map<uint64_t, int> seen;
  for (Gaussian* g : strong) {
    if (seen[g->label]++ > 0) g->label = (*next_label)++;
    const int copies = std::max(1, static_cast<int>(std::lround(g->w)));
    for (int c = 0; c < copies; ++c) {
      // Copies of one component beyond the first are targets it cannot tell apart.
      out.push_back({c == 0 ? g->label : (*next_label)++, g->m, g->P, g->w});
    }
  }
  return out;
}

GmPhdFilter::GmPhdFilter(GmPhdOptions options, std::shared_ptr<const MotionModel> motion,
                         std::shared_ptr<const BirthModel> birth)
    : options_(std::move(options)), motion_(std::move(motion)), birth_(std::move(birth)) {}

StepSummary GmPhdFilter::Step(const std::vector<Vec2>& z, double dt) {
  Mixture predicted =
      Predict(mix_, *motion_, dt, options_.p_survival, options_.spawn, &next_label_);
  for (Gaussian b : birth_->Birth(previous_z_)) {
    b.label = next_label_++;
    predicted.push_back(b);
  }
  UpdaterOptions update = options_.update;
  update.min_weight = std::max(update.min_weight, options_.reduce.prune_threshold);
  const Mixture updated = Update(predicted, z, update);
  StepSummary s;
  for (const Gaussian& g : updated) s.expected_targets += g.w;
  mix_ = Reduce(updated, options_.reduce);
  s.n_components = mix_.size();
  s.states = Extract(&mix_, options_.extract, &next_label_);
  previous_z_ = z;
  return s;
}

}  // namespace heed::tracking
