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
  const CaseIndex index(drive.meta, drive.ego, sites);
  CaseMetricsAccumulator acc(index, drive.meta.eye_point_m, head, options.gaze,
                             options.keep_detections);
  for (size_t i = 0; i < drive.objects.size(); ++i) {
    acc.AddDetection(drive.objects[i], static_cast<uint32_t>(i));
  }
  for (const HeadSample& h : drive.head) acc.AddHeadSample(h.t);
  const std::vector<size_t> head_samples = acc.head_samples();
  std::vector<CaseMetricsResult> metrics = acc.Finish();
  s.n_cases = index.cases().size();
  out.cases = AssembleCaseResults(index, head_samples, std::move(metrics));
  return out;
}

std::vector<CaseResult> AssembleCaseResults(const CaseIndex& index,
                                            const std::vector<size_t>& head_samples,
                                            std::vector<CaseMetricsResult> metrics) {
  std::vector<CaseResult> out;
  out.reserve(index.cases().size());
  for (size_t c = 0; c < index.cases().size(); ++c) {
    CaseResult r;
    r.c = index.cases()[c];
    r.c.n_head_samples = head_samples[c];
    r.metrics = metrics[c].metrics;
    r.detections = std::move(metrics[c].detections);
    out.push_back(std::move(r));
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
