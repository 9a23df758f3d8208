#include "heed/attention/metrics.h"

namespace heed::attention {

CaseMetricsResult ComputeCaseMetrics(const Drive& drive, const Case& c, const ConditionedHead& head,
                                     const GazeOptions& o, bool keep_detections) {
  CaseMetricsResult out;
  CaseMetrics& m = out.metrics;
  HeadSampler sampler(head);
  const Vec2 eye = drive.meta.eye_point_m;
  m.n_detections = c.detections.size();
  if (keep_detections) out.detections.reserve(c.detections.size());
  for (const uint32_t i : c.detections) {
    const Detection& d = drive.objects[i];
    ClassCounts* counts = nullptr;
    switch (d.cls) {
      case ObjectClass::kVehicle:
        counts = &m.vehicle;
        break;
      case ObjectClass::kPedestrian:
        counts = &m.pedestrian;
        break;
      case ObjectClass::kCyclist:
        counts = o.cyclists_as_pedestrians ? &m.pedestrian : nullptr;
        break;
      case ObjectClass::kUnknown:
        ++m.n_unknown;
        break;
    }
    DetectionGaze g;
    g.index = i;
    g.t = d.t;
    g.cls = d.cls;
    g.id = d.id;
    g.in_roi = counts != nullptr && InRoi(d, eye, o);
    if (g.in_roi) {
      const auto yaw = sampler.YawAt(d.t);
      g.angles = ComputeAngles(d, eye, o);
      if (yaw) {
        g.has_head = true;
        g.head_yaw_rad = *yaw;
        g.zone = ClassifyGaze(g.angles, *yaw, o);
        ++counts->n;
        if (g.zone == GazeZone::kFocus) ++counts->n_fv;
        if (g.zone == GazeZone::kPeripheral) ++counts->n_pv;
      } else {
        ++counts->n_nohead;
      }
    }
    if (keep_detections) out.detections.push_back(g);
  }
  const size_t with_head = m.vehicle.n + m.pedestrian.n;
  const size_t all = with_head + m.vehicle.n_nohead + m.pedestrian.n_nohead;
  if (with_head > 0) {
    m.vehicle_share = static_cast<double>(m.vehicle.n) / static_cast<double>(with_head);
  }
  if (all > 0) m.head_coverage = static_cast<double>(with_head) / static_cast<double>(all);
  return out;
}

}  // namespace heed::attention
