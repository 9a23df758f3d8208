// Head pose over a recording (image folder, video file or single image) into docs/method.md
// head.csv: vehicle-frame yaw (left positive), pitch (up positive), roll (right ear down
// positive), confidence. Frames without a face are written with empty angles and confidence 0.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/headpose/estimator.h"

namespace heed::headpose {

// Where the driver camera sits, seen from the driver's head, and the driver's neutral offset.
struct VehicleFrameOptions {
  double camera_yaw_deg = 0.0;    // bearing of the camera from the head (left positive)
  double camera_pitch_deg = 0.0;  // elevation of the camera above the eyes (up positive)
  // Subtracted from the yaw. NaN = calibrate: the median yaw while the car drives straight
  // (needs ego poses), else 0.
  double neutral_yaw_deg = 0.0;
  double straight_min_speed_mps = 5.0;
  double straight_max_yaw_rate_dps = 2.0;
  int min_straight_frames = 30;
  std::string Validate() const;
};

struct VehicleAngles {
  double yaw_deg = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
};

// Head orientation in the vehicle frame (before the neutral offset).
VehicleAngles ToVehicleFrame(const Eigen::Matrix3d& camera_from_head,
                             const VehicleFrameOptions& options);

// The median yaw over frames at times `t` where the ego drives straight above the speed
// threshold; fails when fewer than min_straight_frames qualify.
Result<double> CalibrateNeutralYaw(const std::vector<double>& t, const std::vector<double>& yaw_deg,
                                   const std::vector<EgoPose>& ego,
                                   const VehicleFrameOptions& options);

struct SequenceOptions {
  HeadPoseOptions headpose;
  VehicleFrameOptions vehicle;
  double fps = 0.0;        // image folders without --times: t = index / fps
  std::string times_path;  // CSV with column t (and optionally image) per frame
  std::string calib_path;  // OpenCV intrinsics YAML; empty = default from the image size
  std::string ego_path;    // ego.csv for the neutral calibration
  int threads = 2;
  std::string Validate() const;
};

struct HeadRow {
  double t = 0.0;
  bool ok = false;
  VehicleAngles angles;
  double confidence = 0.0;
  std::string source;  // image file or "video frame N"
  std::string failure;
};

struct SequenceSummary {
  std::vector<HeadRow> rows;
  size_t frames = 0;
  size_t with_face = 0;
  size_t unreadable = 0;
  double neutral_yaw_deg = 0.0;
  bool neutral_calibrated = false;
  double seconds = 0.0;
};

using SequenceProgress = std::function<void(size_t done, size_t total)>;

// INPUT: a folder of images (sorted by name), a video file or one image.
Result<SequenceSummary> ProcessSequence(const std::string& input, const SequenceOptions& options,
                                        std::shared_ptr<const LandmarkModel> landmarks,
                                        const FaceModel& face_model,
                                        const SequenceProgress& progress = nullptr);

// head.csv text (t,yaw_deg,pitch_deg,roll_deg,confidence).
std::string FormatHeadCsv(const SequenceSummary& summary);

}  // namespace heed::headpose
