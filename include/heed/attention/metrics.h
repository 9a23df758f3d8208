// docs/method.md M7: case metrics (paper: "Attention Classification", percentage metric).
#pragma once

#include <optional>
#include <vector>

#include "heed/attention/cases.h"
#include "heed/attention/conditioning.h"
#include "heed/attention/gaze.h"

namespace heed::attention {

struct ClassCounts {
  size_t n = 0;         // ROI detections with head data
  size_t n_nohead = 0;  // ROI detections without head data
  size_t n_fv = 0;
  size_t n_pv = 0;
  double fv() const { return n == 0 ? 0.0 : static_cast<double>(n_fv) / static_cast<double>(n); }
  double pv() const { return n == 0 ? 0.0 : static_cast<double>(n_pv) / static_cast<double>(n); }
  double observed() const { return fv() + pv(); }
  double weighted() const { return fv() + 0.5 * pv(); }
  void Add(const ClassCounts& o) {
    n += o.n;
    n_nohead += o.n_nohead;
    n_fv += o.n_fv;
    n_pv += o.n_pv;
  }
};

struct CaseMetrics {
  ClassCounts vehicle;
  ClassCounts pedestrian;  // includes cyclists unless GazeOptions says otherwise
  size_t n_detections = 0;  // all rows of the case, any class, in or out of the ROI
  size_t n_unknown = 0;     // rows of unknown class (ignored by the metric)
  std::optional<double> vehicle_share;  // empty when no ROI detection with head data
  std::optional<double> head_coverage;  // empty when no ROI detection at all
  // Sets vehicle_share and head_coverage from the counts.
  void FinishShares();
};

// Zone of one detection of a case, for reports and per-object analyses.
struct DetectionGaze {
  uint32_t index = 0;  // row of objects.csv, 0-based (file line = index + 2)
  double t = 0.0;
  ObjectClass cls = ObjectClass::kUnknown;
  int64_t id = -1;
  double x_m = 0.0, y_m = 0.0;  // vehicle frame
  bool in_roi = false;
  bool has_head = false;
  double head_yaw_rad = 0.0;
  ObjectAngles angles;
  GazeZone zone = GazeZone::kNotObserved;
};

// M4 + M5 for one detection: ROI, head data at its time, zone. Counts it into `m`.
DetectionGaze EvaluateDetection(const Detection& d, uint32_t index, Vec2 eye, HeadSampler& head,
                                const GazeOptions& options, CaseMetrics* m);

struct CaseMetricsResult {
  CaseMetrics metrics;
  std::vector<DetectionGaze> detections;  // filled only when asked for
};

CaseMetricsResult ComputeCaseMetrics(const Drive& drive, const Case& c, const ConditionedHead& head,
                                     const GazeOptions& options, bool keep_detections = false);

// M6 + M7 streamed: detections are fed one at a time (in non-decreasing time for speed) and
// counted into the cases of a CaseIndex, without keeping the drive's detections in memory.
// Several accumulators can take consecutive parts of objects.csv on several threads and be
// merged in file order.
class CaseMetricsAccumulator {
 public:
  CaseMetricsAccumulator(const CaseIndex& index, Vec2 eye, const ConditionedHead& head,
                         const GazeOptions& options, bool keep_detections);
  // `row` is the detection's 0-based row in objects.csv (or in this accumulator's part).
  void AddDetection(const Detection& d, uint32_t row);
  void AddHeadSample(double t);
  // Adds `later`, which took the rows after this one's; its row numbers are shifted by
  // `row_offset`.
  void Merge(CaseMetricsAccumulator&& later, uint32_t row_offset);
  // The metrics of every case of the index, in its order.
  std::vector<CaseMetricsResult> Finish();
  const std::vector<size_t>& head_samples() const { return head_samples_; }

 private:
  const CaseIndex* index_;
  Vec2 eye_;
  HeadSampler head_;
  const GazeOptions* options_;
  bool keep_detections_;
  CaseIndex::Cursor detection_cursor_, head_cursor_;
  std::vector<CaseMetricsResult> cases_;
  std::vector<size_t> head_samples_;
  std::vector<size_t> matched_;  // scratch: cases of the current detection
};

}  // namespace heed::attention
