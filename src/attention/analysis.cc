#include "heed/attention/analysis.h"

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
  DriveAnalysis out;
  DriveSummary& s = out.summary;
  s.drive = drive.meta.drive;
  s.driver = drive.meta.driver;
  s.source = drive.source;
  s.n_object_rows = drive.objects.size();
  s.n_unknown_class_rows = drive.unknown_class_rows;
  const ConditionedHead head = ConditionHeadYaw(drive.head, options.head);
  s.n_head_rows = head.n_input;
  s.n_head_invalid = head.n_invalid;
  s.n_head_outliers = head.n_outliers;
  std::vector<Case> cases = SplitCases(drive, sites);
  s.n_cases = cases.size();
  out.cases.reserve(cases.size());
  for (Case& c : cases) {
    CaseResult r;
    auto m = ComputeCaseMetrics(drive, c, head, options.gaze, options.keep_detections);
    r.metrics = m.metrics;
    r.detections = std::move(m.detections);
    c.detections.clear();
    c.detections.shrink_to_fit();
    r.c = std::move(c);
    out.cases.push_back(std::move(r));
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
