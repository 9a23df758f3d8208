// docs/method.md M4 (region of interest) and M5 (focus / peripheral vision zones).
#pragma once

#include <cstdint>
#include <string>

#include "heed/core/drive.h"
#include "heed/core/geometry.h"

namespace heed::attention {

struct GazeOptions {
  // M4: 0 < x <= roi_ahead_m, |y| <= roi_side_m, |bearing from the eye| <= roi_half_fov_deg.
  double roi_ahead_m = 15.0;
  double roi_side_m = 10.0;
  double roi_half_fov_deg = 45.0;
  // M5: FV when the off-axis angle is <= fv_half_deg, PV when <= pv_outer_deg.
  double fv_half_deg = 5.0;
  double pv_outer_deg = 10.0;
  // Object radius when width_m/length_m are not both given.
  double vehicle_radius_m = 1.0;
  double pedestrian_radius_m = 0.3;
  double cyclist_radius_m = 0.6;
  bool cyclists_as_pedestrians = true;  // vulnerable road users counted together
  std::string Validate() const;
};

enum class GazeZone : uint8_t { kNotObserved = 0, kPeripheral = 1, kFocus = 2 };
const char* GazeZoneName(GazeZone z);

struct ObjectAngles {
  double bearing_rad = 0.0;     // from the eye point, left positive
  double half_width_rad = 0.0;  // angular half-width of the object
  double distance_m = 0.0;
};

bool InRoi(const Detection& d, Vec2 eye_m, const GazeOptions& o);
ObjectAngles ComputeAngles(const Detection& d, Vec2 eye_m, const GazeOptions& o);
// Off-axis angle between the head direction and the nearest edge of the object (>= 0).
double OffAxisRad(const ObjectAngles& a, double head_yaw_rad);
GazeZone ClassifyGaze(const ObjectAngles& a, double head_yaw_rad, const GazeOptions& o);

}  // namespace heed::attention
