// The KITTI tracking evaluation of the tracker (protocol of the perception issue): ground truth
// = every non-DontCare object of label_02/SEQ.txt in the vehicle frame (x = Z, y = -X) inside
// 0 < x <= 40 m, |y| <= 20 m; detections = each truth kept with probability 0.9 plus N(0, 0.2 m)
// noise per axis, plus Poisson clutter of mean 2 per frame in that region; 10 Hz; ego motion from
// poses/SEQ.txt; one GM-PHD filter per class running in the world (frame-0) plane.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/io/kitti.h"

namespace heed::tracking {

// A detection in the vehicle frame (x ahead, y left); cls 0 vehicle, 1 pedestrian, 2 cyclist.
struct KittiDetection {
  int cls = 0;
  double x_m = 0.0;
  double y_m = 0.0;
};

// Detections of the labels of `frame` (all of them, the whole scene) that the protocol kept
// (`kept[i]` for objects[i]), in place of truth + N(0, noise_sd_m): e.g. their 2D boxes
// localised in a lidar scan. Clutter is added as usual; detections outside the region are
// dropped.
using KittiDetector = std::function<Result<std::vector<KittiDetection>>(
    int frame, const std::vector<io::KittiObject>& objects, const std::vector<bool>& kept)>;

struct KittiOptions {
  uint64_t seed = 1;
  double x_max_m = 40.0;
  double y_max_m = 20.0;
  double p_keep = 0.9;
  double noise_sd_m = 0.2;
  double measurement_sd_m = 0.2;  // the filters' measurement noise (R = sd^2 I)
  double clutter_mean = 2.0;
  double ospa_c_m = 5.0;
  double ospa_p = 1.0;
  double id_gate_m = 2.0;
  KittiDetector detector;  // empty: truth + noise (the protocol)
  std::string Validate() const;
};

struct TrackingScore {
  double mean_ospa_m = 0.0;                 // over frames
  double mean_abs_cardinality_error = 0.0;  // over frames
  size_t id_switches = 0;
  size_t frames = 0;
  size_t truth_objects = 0;  // truth rows in the region
};

struct KittiSummary {
  std::string sequence;
  TrackingScore overall;
  std::map<std::string, TrackingScore> per_class;  // vehicle, pedestrian, cyclist
  double seconds_per_frame = 0.0;                  // the three filters
};

Result<KittiSummary> EvalKittiSequence(const std::string& kitti_dir, const std::string& sequence,
                                       const KittiOptions& options);

}  // namespace heed::tracking
