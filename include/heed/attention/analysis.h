// The offline method end to end (docs/method.md M3-M8) over drives already in memory.
#pragma once

#include <string>
#include <vector>

#include "heed/attention/cascade.h"
#include "heed/attention/cases.h"
#include "heed/attention/conditioning.h"
#include "heed/attention/evidence.h"
#include "heed/attention/gaze.h"
#include "heed/attention/kmeans.h"
#include "heed/attention/metrics.h"

namespace heed::attention {

enum class Method {
  kPaper,  // docs/method.md M3-M8 exactly (the default)
  kHeed,   // per-road-user evidence (evidence.h), label-free threshold; scenario as M8
};

struct AnalysisOptions {
  Method method = Method::kPaper;
  HeadConditioningOptions head;
  GazeOptions gaze;
  EligibilityOptions eligibility;
  KMeansOptions kmeans;
  EvidenceOptions evidence;       // Method::kHeed
  bool keep_detections = false;  // keep the per-detection gaze of every case (detections.csv)
  std::string Validate() const;
  // Whether the per-detection gaze is needed internally or asked for.
  bool NeedsDetections() const { return keep_detections || method == Method::kHeed; }
};

struct DriveSummary {
  std::string drive, driver, source;
  size_t n_head_rows = 0, n_head_invalid = 0, n_head_outliers = 0;
  size_t n_object_rows = 0, n_unknown_class_rows = 0;
  size_t n_cases = 0;
};

struct CaseResult {
  Case c;  // `c.detections` is emptied after the metrics to bound memory
  CaseMetrics metrics;
  std::vector<DetectionGaze> detections;  // only with AnalysisOptions::keep_detections
  std::optional<CaseEvidence> evidence;   // only with Method::kHeed
};

struct DriveAnalysis {
  DriveSummary summary;
  std::vector<CaseResult> cases;
};

// The case results of a drive from its index and accumulated metrics (in the index's order).
std::vector<CaseResult> AssembleCaseResults(const CaseIndex& index,
                                            const std::vector<size_t>& head_samples,
                                            std::vector<CaseMetricsResult> metrics);

// Per-case evidence (Method::kHeed) for the cases of one drive; drops the per-detection gaze
// afterwards unless options.keep_detections.
void AddEvidence(const std::vector<EgoPose>& ego, const HeadContext& head,
                 const AnalysisOptions& options, std::vector<CaseResult>* cases);

// M3, M6, M7 for one drive.
DriveAnalysis AnalyzeDrive(const Drive& drive, const std::vector<Site>& sites,
                           const AnalysisOptions& options);
// The same with the head already conditioned (M3) by the caller.
DriveAnalysis AnalyzeDrive(const Drive& drive, const ConditionedHead& head,
                           const std::vector<Site>& sites, const AnalysisOptions& options);

struct StudyClassification {
  CascadeModel model;
  bool fitted = false;             // false when a given model was applied
  std::vector<CaseLabels> labels;  // one per case
};

// M8: fits the cascade on the cases (or applies `model` when given) and labels them.
Result<StudyClassification> ClassifyCases(const std::vector<CaseResult>& cases,
                                          const AnalysisOptions& options,
                                          const CascadeModel* model);

}  // namespace heed::attention
