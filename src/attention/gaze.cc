#include "heed/attention/gaze.h"

#include <algorithm>
#include <cmath>

#include "heed/core/angles.h"

namespace heed::attention {

std::string GazeOptions::Validate() const {
  if (!(roi_ahead_m > 0.0)) return "roi_ahead_m must be > 0";
  if (!(roi_side_m > 0.0)) return "roi_side_m must be > 0";
  if (!(roi_half_fov_deg > 0.0 && roi_half_fov_deg <= 180.0)) {
    return "roi_half_fov_deg must be in (0, 180]";
  }
  if (!(fv_half_deg >= 0.0)) return "fv_half_deg must be >= 0";
  if (!(pv_outer_deg >= fv_half_deg)) return "pv_outer_deg must be >= fv_half_deg";
  if (!(vehicle_radius_m >= 0.0 && pedestrian_radius_m >= 0.0 && cyclist_radius_m >= 0.0)) {
    return "object radii must be >= 0";
  }
  return {};
}

const char* GazeZoneName(GazeZone z) {
  switch (z) {
    case GazeZone::kFocus:
      return "fv";
    case GazeZone::kPeripheral:
      return "pv";
    case GazeZone::kNotObserved:
      break;
  }
  return "none";
}

bool InRoi(const Detection& d, Vec2 eye_m, const GazeOptions& o) {
  if (!(d.x_m > 0.0 && d.x_m <= o.roi_ahead_m && std::abs(d.y_m) <= o.roi_side_m)) return false;
  const double b = std::atan2(d.y_m - eye_m.y, d.x_m - eye_m.x);
  // Compared in degrees, like the zones, so that implementations agree at the boundary.
  return RadToDeg(std::abs(b)) <= o.roi_half_fov_deg;
}

ObjectAngles ComputeAngles(const Detection& d, Vec2 eye_m, const GazeOptions& o) {
  ObjectAngles a;
  const double dx = d.x_m - eye_m.x, dy = d.y_m - eye_m.y;
  a.bearing_rad = std::atan2(dy, dx);
  a.distance_m = std::hypot(dx, dy);
  double r = 0.0;
  if (std::isfinite(d.width_m) && std::isfinite(d.length_m)) {
    r = (d.width_m + d.length_m) / 4.0;
  } else {
    switch (d.cls) {
      case ObjectClass::kVehicle:
        r = o.vehicle_radius_m;
        break;
      case ObjectClass::kPedestrian:
        r = o.pedestrian_radius_m;
        break;
      case ObjectClass::kCyclist:
        r = o.cyclist_radius_m;
        break;
      case ObjectClass::kUnknown:
        r = 0.0;
        break;
    }
  }
  a.half_width_rad = a.distance_m > r ? std::atan(r / a.distance_m) : kPi / 2.0;
  return a;
}

double OffAxisRad(const ObjectAngles& a, double head_yaw_rad) {
  return std::max(0.0, std::abs(WrapRad(a.bearing_rad - head_yaw_rad)) - a.half_width_rad);
}

GazeZone ClassifyGaze(const ObjectAngles& a, double head_yaw_rad, const GazeOptions& o) {
  const double delta_deg = RadToDeg(OffAxisRad(a, head_yaw_rad));
  if (delta_deg <= o.fv_half_deg) return GazeZone::kFocus;
  if (delta_deg <= o.pv_outer_deg) return GazeZone::kPeripheral;
  return GazeZone::kNotObserved;
}

}  // namespace heed::attention
