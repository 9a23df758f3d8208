// METHOD.md M7: case metrics (paper: "Attention Classification", percentage metric).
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
};

struct CaseMetrics {
  ClassCounts vehicle;
  ClassCounts pedestrian;  // includes cyclists unless GazeOptions says otherwise
  size_t n_detections = 0;  // all rows of the case, any class, in or out of the ROI
  size_t n_unknown = 0;     // rows of unknown class (ignored by the metric)
  std::optional<double> vehicle_share;  // empty when no ROI detection with head data
  std::optional<double> head_coverage;  // empty when no ROI detection at all
};

// Zone of one detection of a case, for reports and per-object analyses.
struct DetectionGaze {
  uint32_t index = 0;  // into Drive::objects (0-based; objects.csv line = index + 2)
  double t = 0.0;
  ObjectClass cls = ObjectClass::kUnknown;
  int64_t id = -1;
  bool in_roi = false;
  bool has_head = false;
  double head_yaw_rad = 0.0;
  ObjectAngles angles;
  GazeZone zone = GazeZone::kNotObserved;
};

struct CaseMetricsResult {
  CaseMetrics metrics;
  std::vector<DetectionGaze> detections;  // filled only when asked for
};

CaseMetricsResult ComputeCaseMetrics(const Drive& drive, const Case& c, const ConditionedHead& head,
                                     const GazeOptions& options, bool keep_detections = false);

}  // namespace heed::attention
