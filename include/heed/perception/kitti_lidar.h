// The localisation check on KITTI geometry (perception issue): a lidar scan is synthesised from
// the 3D boxes of a frame (a 64-beam scanner ray-cast against the boxes and a ground plane, with
// range noise) in the sequence's real calibration, the real 2D boxes of label_02 are localised
// in it, and the recovered centres are compared with the boxes' centres.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/io/kitti.h"
#include "heed/perception/lidar_camera.h"

namespace heed::perception {

using io::KittiCalib;
using io::KittiObject;
using io::ReadKittiCalib;
using io::ReadKittiLabels;

struct ScanOptions {
  int beams = 64;
  double elevation_min_deg = -24.8;
  double elevation_max_deg = 2.0;
  double azimuth_step_deg = 0.17;
  double azimuth_half_fov_deg = 50.0;  // around the forward axis (the front camera's view)
  double range_noise_sd_m = 0.02;
  double max_range_m = 80.0;
};

// Points (lidar frame) of the first surface each beam hits: the boxes or the ground plane at
// rectified-camera height `ground_y_m`.
std::vector<Eigen::Vector3d> SynthesiseScan(const std::vector<KittiObject>& objects,
                                            const KittiCalib& calib, double ground_y_m,
                                            const ScanOptions& options, uint64_t seed);

// The scan seed of `frame` in a run with `seed` (both KITTI evaluations use the same scans).
inline uint64_t FrameSeed(uint64_t seed, int frame) {
  return seed * 1000003 + static_cast<uint64_t>(frame);
}

// One frame of the check: the scan synthesised from all of `objects` (one frame's labels) with
// the ground at their median bottom height, and their 2D boxes localised in it (vans, trucks and
// trams with their own size). One result per object, in order.
struct KittiFrameLocalisation {
  std::vector<LocalisedObject> objects;
  double seconds = 0.0;  // LocaliseBoxes alone
};
Result<KittiFrameLocalisation> LocaliseKittiFrame(const std::vector<KittiObject>& objects,
                                                  const KittiCalib& calib, const ScanOptions& scan,
                                                  const LocaliserOptions& localiser, uint64_t seed);

struct LocalisationEvalOptions {
  int frame_step = 10;        // every Nth frame of each sequence
  double max_range_m = 30.0;  // objects scored within this distance
  double pass_m = 0.3;        // the threshold
  uint64_t seed = 1;
  ScanOptions scan;
  LocaliserOptions localiser;
  std::string Validate() const;
};

struct LocalisationScore {
  size_t objects = 0;    // unoccluded, untruncated, within range
  size_t localised = 0;  // a centre came out
  size_t within = 0;     // error <= pass_m (not localised counts as a miss)
  double fraction_within = 0.0;
  double median_error_m = 0.0;  // over localised
  double p95_error_m = 0.0;
  double mean_points_error_m = 0.0;  // the plain mean of the cluster's points, for comparison
};

// One scored object: where the localiser is weak, object by object (heed eval kitti-localisation
// --errors-csv).
struct LocalisedRecord {
  std::string sequence;
  int frame = 0;
  int64_t track = -1;
  std::string type;  // KITTI type (Car, Van, Pedestrian, ...)
  double range_m = 0.0;
  double length_m = 0.0, width_m = 0.0, height_m = 0.0, ry_rad = 0.0;  // the label's box
  bool localised = false;
  double error_m = 0.0;                     // bird's-eye distance to the box centre
  double error_x_m = 0.0, error_y_m = 0.0;  // vehicle frame: + ahead / + left of the truth
  int points = 0;                           // in the chosen object
  double points_mean_error_m = 0.0;         // of the plain mean of the chosen object's points
};

struct LocalisationEval {
  std::vector<LocalisedRecord> records;  // every scored object, in sequence and frame order
  LocalisationScore overall;
  std::map<std::string, LocalisationScore> per_class;
  std::map<std::string, LocalisationScore> per_sequence;
  size_t frames = 0;
  double seconds_per_frame = 0.0;  // localisation only (scan synthesis excluded)
};

Result<LocalisationEval> EvalKittiLocalisation(const std::string& kitti_dir,
                                               const std::vector<std::string>& sequences,
                                               const LocalisationEvalOptions& options);

}  // namespace heed::perception
