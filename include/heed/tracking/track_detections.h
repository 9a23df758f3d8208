// `heed track` as a library function: detections in the vehicle frame, one GM-PHD filter per
// class run in the map frame (with the ego poses; without them the vehicle frame is the map
// frame), tracked states back in the vehicle frame with track ids.
#pragma once

#include <cstddef>
#include <vector>

#include "heed/core/drive.h"
#include "heed/tracking/config.h"

namespace heed::tracking {

struct TrackedDetections {
  std::vector<Detection> states;  // t, id, class, x_m, y_m of every extracted state, in time order
  size_t scans = 0;               // distinct detection times
  size_t track_ids = 0;
};

// `detections` sorted by time (non-decreasing); those of class kUnknown must be left out by the
// caller. A scan is the set of detections of one time.
TrackedDetections TrackDetections(const std::vector<Detection>& detections,
                                  const std::vector<EgoPose>& ego, const TrackerConfig& config);

}  // namespace heed::tracking
