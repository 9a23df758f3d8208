// docs/method.md M8: the cascaded K-Means classification (paper: "Attention Classification").
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "heed/attention/kmeans.h"
#include "heed/attention/metrics.h"
#include "heed/core/status.h"

namespace heed::attention {

struct EligibilityOptions {
  size_t min_detections = 10;     // n_vehicle + n_pedestrian
  double min_head_coverage = 0.5;
  std::string Validate() const;
};

// One fitted 2-cluster classifier: centroids and which cluster carries the "positive"
// label (regular attention, or Scenario I).
struct BinaryClassifier {
  std::string name;                    // vehicle | pedestrian | attention | scenario
  std::vector<std::string> features;   // feature names, for model.json
  std::array<std::vector<double>, 2> centroids;
  std::array<std::string, 2> labels;   // label of each cluster, e.g. {"regular", "low"}
  std::array<size_t, 2> sizes{0, 0};   // fitting samples per cluster
  int positive = 0;                    // index of the regular / Scenario I cluster

  int Nearest(const std::vector<double>& x) const;
  // (d_negative - d_positive) / (d_negative + d_positive), 0 when both distances are 0.
  double Score(const std::vector<double>& x) const;
};

struct CascadeModel {
  std::string method = "paper";  // "paper": the cascade; "heed": evidence threshold + scenario
  BinaryClassifier vehicle, pedestrian, attention, scenario;  // "heed" uses `scenario` only
  double evidence_threshold = 0.5;  // "heed": regular when the case evidence reaches this
};

// The features the cascade needs from one case.
struct CaseFeatures {
  size_t n_vehicle = 0, n_pedestrian = 0;
  double fv_vehicle = 0, pv_vehicle = 0, fv_pedestrian = 0, pv_pedestrian = 0;
  std::optional<double> vehicle_share, head_coverage;
};
CaseFeatures FeaturesOf(const CaseMetrics& m);
bool IsEligible(const CaseFeatures& f, const EligibilityOptions& o);

struct CaseLabels {
  bool eligible = false;
  std::optional<double> s_vehicle, s_pedestrian;  // empty for ineligible cases
  std::string scenario;   // I | II | "" (ineligible)
  std::string attention;  // regular | low | insufficient
};

// Fits the four classifiers on the eligible cases. Errors (kCannotFit) name the classifier.
Result<CascadeModel> FitCascade(const std::vector<CaseFeatures>& cases,
                                const EligibilityOptions& eligibility, const KMeansOptions& kmeans);
// Labels every case with a fitted (or loaded) model by nearest centroid.
std::vector<CaseLabels> ApplyCascade(const CascadeModel& model,
                                     const std::vector<CaseFeatures>& cases,
                                     const EligibilityOptions& eligibility);

}  // namespace heed::attention
