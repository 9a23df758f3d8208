#include "heed/attention/cascade.h"

#include <cmath>

#include <fmt/format.h>

namespace heed::attention {
namespace {

std::vector<double> VehicleVec(const CaseFeatures& f) { return {f.fv_vehicle, f.pv_vehicle}; }
std::vector<double> PedestrianVec(const CaseFeatures& f) {
  return {f.fv_pedestrian, f.pv_pedestrian};
}

// Fits one 2-means classifier; `positive_score` ranks centroids (the larger is positive).
template <typename ScoreFn>
Result<BinaryClassifier> FitBinary(const std::string& name, std::vector<std::string> features,
                                   const std::vector<std::vector<double>>& x,
                                   std::array<std::string, 2> labels_pos_neg,
                                   const KMeansOptions& kmeans, ScoreFn positive_score) {
  KMeansOptions o = kmeans;
  o.k = 2;
  auto km = KMeans(x, o);
  if (!km) return km.status().WithContext(fmt::format("{} classifier", name));
  BinaryClassifier c;
  c.name = name;
  c.features = std::move(features);
  c.centroids = {km->centroids[0], km->centroids[1]};
  c.sizes = {km->sizes[0], km->sizes[1]};
  c.positive = positive_score(c.centroids[1]) > positive_score(c.centroids[0]) ? 1 : 0;
  c.labels[static_cast<size_t>(c.positive)] = labels_pos_neg[0];
  c.labels[static_cast<size_t>(1 - c.positive)] = labels_pos_neg[1];
  return c;
}

double WeightedScore(const std::vector<double>& c) { return c[0] + 0.5 * c[1]; }
double SumScore(const std::vector<double>& c) { return c[0] + c[1]; }
double FirstScore(const std::vector<double>& c) { return c[0]; }

}  // namespace

std::string EligibilityOptions::Validate() const {
  if (!(min_head_coverage >= 0.0 && min_head_coverage <= 1.0)) {
    return "min_head_coverage must be in [0, 1]";
  }
  return {};
}

int BinaryClassifier::Nearest(const std::vector<double>& x) const {
  return SquaredDistance(x, centroids[1]) < SquaredDistance(x, centroids[0]) ? 1 : 0;
}

double BinaryClassifier::Score(const std::vector<double>& x) const {
  const double d_pos = std::sqrt(SquaredDistance(x, centroids[static_cast<size_t>(positive)]));
  const double d_neg = std::sqrt(SquaredDistance(x, centroids[static_cast<size_t>(1 - positive)]));
  const double sum = d_pos + d_neg;
  return sum == 0.0 ? 0.0 : (d_neg - d_pos) / sum;
}

CaseFeatures FeaturesOf(const CaseMetrics& m) {
  CaseFeatures f;
  f.n_vehicle = m.vehicle.n;
  f.n_pedestrian = m.pedestrian.n;
  f.fv_vehicle = m.vehicle.fv();
  f.pv_vehicle = m.vehicle.pv();
  f.fv_pedestrian = m.pedestrian.fv();
  f.pv_pedestrian = m.pedestrian.pv();
  f.vehicle_share = m.vehicle_share;
  f.head_coverage = m.head_coverage;
  return f;
}

bool IsEligible(const CaseFeatures& f, const EligibilityOptions& o) {
  return f.n_vehicle + f.n_pedestrian >= o.min_detections && f.head_coverage.has_value() &&
         *f.head_coverage >= o.min_head_coverage;
}

Result<CascadeModel> FitCascade(const std::vector<CaseFeatures>& cases,
                                const EligibilityOptions& eligibility,
                                const KMeansOptions& kmeans) {
  std::vector<const CaseFeatures*> eligible;
  for (const auto& f : cases) {
    if (IsEligible(f, eligibility)) eligible.push_back(&f);
  }
  if (eligible.size() < 2) {
    return CannotFit(fmt::format("{} eligible case(s) of {} (need >= {} ROI detections with head "
                                 "data and head coverage >= {}); at least 2 are needed to fit",
                                 eligible.size(), cases.size(), eligibility.min_detections,
                                 eligibility.min_head_coverage));
  }
  CascadeModel m;
  std::vector<std::vector<double>> xv, xp, xs;
  for (const auto* f : eligible) {
    if (f->n_vehicle > 0) xv.push_back(VehicleVec(*f));
    if (f->n_pedestrian > 0) xp.push_back(PedestrianVec(*f));
    xs.push_back({*f->vehicle_share});
  }
  auto v = FitBinary("vehicle", {"fv_vehicle", "pv_vehicle"}, xv, {"regular", "low"}, kmeans,
                     WeightedScore);
  if (!v) return v.status();
  m.vehicle = std::move(*v);
  auto p = FitBinary("pedestrian", {"fv_pedestrian", "pv_pedestrian"}, xp, {"regular", "low"},
                     kmeans, WeightedScore);
  if (!p) return p.status();
  m.pedestrian = std::move(*p);
  std::vector<std::vector<double>> xa;
  for (const auto* f : eligible) {
    const double sv = f->n_vehicle > 0 ? m.vehicle.Score(VehicleVec(*f)) : 0.0;
    const double sp = f->n_pedestrian > 0 ? m.pedestrian.Score(PedestrianVec(*f)) : 0.0;
    xa.push_back({sv, sp});
  }
  auto a = FitBinary("attention", {"s_vehicle", "s_pedestrian"}, xa, {"regular", "low"}, kmeans,
                     SumScore);
  if (!a) return a.status();
  m.attention = std::move(*a);
  auto s = FitBinary("scenario", {"vehicle_share"}, xs, {"I", "II"}, kmeans, FirstScore);
  if (!s) return s.status();
  m.scenario = std::move(*s);
  return m;
}

std::vector<CaseLabels> ApplyCascade(const CascadeModel& model,
                                     const std::vector<CaseFeatures>& cases,
                                     const EligibilityOptions& eligibility) {
  std::vector<CaseLabels> out(cases.size());
  for (size_t i = 0; i < cases.size(); ++i) {
    const CaseFeatures& f = cases[i];
    CaseLabels& l = out[i];
    l.eligible = IsEligible(f, eligibility);
    if (!l.eligible) {
      l.attention = "insufficient";
      continue;
    }
    const double sv = f.n_vehicle > 0 ? model.vehicle.Score(VehicleVec(f)) : 0.0;
    const double sp = f.n_pedestrian > 0 ? model.pedestrian.Score(PedestrianVec(f)) : 0.0;
    l.s_vehicle = sv;
    l.s_pedestrian = sp;
    l.attention = model.attention.labels[static_cast<size_t>(model.attention.Nearest({sv, sp}))];
    l.scenario =
        model.scenario.labels[static_cast<size_t>(model.scenario.Nearest({*f.vehicle_share}))];
  }
  return out;
}

}  // namespace heed::attention
