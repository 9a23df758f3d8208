#include "heed/attention/metrics.h"

namespace heed::attention {

void CaseMetrics::FinishShares() {
  const size_t with_head = vehicle.n + pedestrian.n;
  const size_t all = with_head + vehicle.n_nohead + pedestrian.n_nohead;
  vehicle_share.reset();
  head_coverage.reset();
  if (with_head > 0) {
    vehicle_share = static_cast<double>(vehicle.n) / static_cast<double>(with_head);
  }
  if (all > 0) head_coverage = static_cast<double>(with_head) / static_cast<double>(all);
}

DetectionGaze EvaluateDetection(const Detection& d, uint32_t index, Vec2 eye, HeadSampler& head,
                                const GazeOptions& o, CaseMetrics* m) {
  ++m->n_detections;
  ClassCounts* counts = nullptr;
  switch (d.cls) {
    case ObjectClass::kVehicle:
      counts = &m->vehicle;
      break;
    case ObjectClass::kPedestrian:
      counts = &m->pedestrian;
      break;
    case ObjectClass::kCyclist:
      counts = o.cyclists_as_pedestrians ? &m->pedestrian : nullptr;
      break;
    case ObjectClass::kUnknown:
      ++m->n_unknown;
      break;
  }
  DetectionGaze g;
  g.index = index;
  g.t = d.t;
  g.cls = d.cls;
  g.id = d.id;
  g.x_m = d.x_m;
  g.y_m = d.y_m;
  g.in_roi = counts != nullptr && InRoi(d, eye, o);
  if (!g.in_roi) return g;
  g.angles = ComputeAngles(d, eye, o);
  const auto yaw = head.YawAt(d.t);
  if (!yaw) {
    ++counts->n_nohead;
    return g;
  }
  g.has_head = true;
  g.head_yaw_rad = *yaw;
  g.zone = ClassifyGaze(g.angles, *yaw, o);
  ++counts->n;
  if (g.zone == GazeZone::kFocus) ++counts->n_fv;
  if (g.zone == GazeZone::kPeripheral) ++counts->n_pv;
  return g;
}

CaseMetricsResult ComputeCaseMetrics(const Drive& drive, const Case& c, const ConditionedHead& head,
                                     const GazeOptions& o, bool keep_detections) {
  CaseMetricsResult out;
  HeadSampler sampler(head);
  if (keep_detections) out.detections.reserve(c.detections.size());
  for (const uint32_t i : c.detections) {
    DetectionGaze g =
        EvaluateDetection(drive.objects[i], i, drive.meta.eye_point_m, sampler, o, &out.metrics);
    if (keep_detections) out.detections.push_back(g);
  }
  out.metrics.FinishShares();
  return out;
}

CaseMetricsAccumulator::CaseMetricsAccumulator(const CaseIndex& index, Vec2 eye,
                                               const ConditionedHead& head,
                                               const GazeOptions& options, bool keep_detections)
    : index_(&index),
      eye_(eye),
      head_(head),
      options_(&options),
      keep_detections_(keep_detections),
      detection_cursor_(index.NewCursor()),
      head_cursor_(index.NewCursor()),
      cases_(index.cases().size()),
      head_samples_(index.cases().size(), 0) {}

void CaseMetricsAccumulator::AddDetection(const Detection& d, uint32_t row) {
  matched_.clear();
  index_->ForEachCase(d.t, detection_cursor_, [&](size_t c) { matched_.push_back(c); });
  if (matched_.empty()) return;
  // Evaluate once; a detection in overlapping sites counts in each of them.
  CaseMetrics delta;
  const DetectionGaze g = EvaluateDetection(d, row, eye_, head_, *options_, &delta);
  for (const size_t c : matched_) {
    CaseMetrics& m = cases_[c].metrics;
    m.vehicle.Add(delta.vehicle);
    m.pedestrian.Add(delta.pedestrian);
    m.n_detections += delta.n_detections;
    m.n_unknown += delta.n_unknown;
    if (keep_detections_) cases_[c].detections.push_back(g);
  }
}

void CaseMetricsAccumulator::AddHeadSample(double t) {
  index_->ForEachCase(t, head_cursor_, [&](size_t c) { ++head_samples_[c]; });
}

void CaseMetricsAccumulator::Merge(CaseMetricsAccumulator&& later, uint32_t row_offset) {
  for (size_t c = 0; c < cases_.size(); ++c) {
    CaseMetrics& m = cases_[c].metrics;
    const CaseMetrics& o = later.cases_[c].metrics;
    m.vehicle.Add(o.vehicle);
    m.pedestrian.Add(o.pedestrian);
    m.n_detections += o.n_detections;
    m.n_unknown += o.n_unknown;
    head_samples_[c] += later.head_samples_[c];
    for (DetectionGaze g : later.cases_[c].detections) {
      g.index += row_offset;
      cases_[c].detections.push_back(g);
    }
  }
}

std::vector<CaseMetricsResult> CaseMetricsAccumulator::Finish() {
  for (auto& c : cases_) c.metrics.FinishShares();
  return std::move(cases_);
}

}  // namespace heed::attention
