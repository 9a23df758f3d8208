#include "heed/attention/analysis.h"

#include <future>

namespace heed::attention {

std::string AnalysisOptions::Validate() const {
  if (auto e = head.Validate(); !e.empty()) return "head: " + e;
  if (auto e = gaze.Validate(); !e.empty()) return "gaze: " + e;
  if (auto e = eligibility.Validate(); !e.empty()) return "eligibility: " + e;
  if (auto e = kmeans.Validate(); !e.empty()) return "kmeans: " + e;
  return {};
}

DriveAnalysis AnalyzeDrive(const Drive& drive, const std::vector<Site>& sites,
                           const AnalysisOptions& options) {
  return AnalyzeDrive(drive, ConditionHeadYaw(drive.head, options.head), sites, options);
}

DriveAnalysis AnalyzeDrive(const Drive& drive, const ConditionedHead& head,
                           const std::vector<Site>& sites, const AnalysisOptions& options) {
  DriveAnalysis out;
  DriveSummary& s = out.summary;
  s.drive = drive.meta.drive;
  s.driver = drive.meta.driver;
  s.source = drive.source;
  s.n_object_rows = drive.objects.size();
  s.n_unknown_class_rows = drive.unknown_class_rows;
  s.n_head_rows = head.n_input;
  s.n_head_invalid = head.n_invalid;
  s.n_head_outliers = head.n_outliers;
  std::vector<Case> cases = SplitCases(drive, sites);
  s.n_cases = cases.size();
  out.cases.resize(cases.size());
  // Cases are independent: compute their metrics on two threads.
  auto work = [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      auto m = ComputeCaseMetrics(drive, cases[i], head, options.gaze, options.keep_detections);
      CaseResult& r = out.cases[i];
      r.metrics = m.metrics;
      r.detections = std::move(m.detections);
      cases[i].detections.clear();
      cases[i].detections.shrink_to_fit();
      r.c = std::move(cases[i]);
    }
  };
  // Split by detection count so both halves carry about the same work.
  size_t total = 0;
  for (const Case& c : cases) total += c.detections.size();
  size_t split = 0, acc = 0;
  while (split < cases.size() && acc < total / 2) acc += cases[split++].detections.size();
  if (cases.size() >= 2 && total >= 20000) {
    auto other = std::async(std::launch::async, work, split, cases.size());
    work(0, split);
    other.get();
  } else {
    work(0, cases.size());
  }
  return out;
}

Result<StudyClassification> ClassifyCases(const std::vector<CaseResult>& cases,
                                          const AnalysisOptions& options,
                                          const CascadeModel* model) {
  std::vector<CaseFeatures> features;
  features.reserve(cases.size());
  for (const auto& c : cases) features.push_back(FeaturesOf(c.metrics));
  StudyClassification out;
  if (model != nullptr) {
    out.model = *model;
  } else {
    auto fitted = FitCascade(features, options.eligibility, options.kmeans);
    if (!fitted) return fitted.status();
    out.model = std::move(*fitted);
    out.fitted = true;
  }
  out.labels = ApplyCascade(out.model, features, options.eligibility);
  return out;
}

}  // namespace heed::attention
