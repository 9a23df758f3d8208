// Head pose from 68 facial landmarks: the paper's four-point IPPE and a full solver on a 3D
// mean face, plus the angle convention.
//
// Angles (degrees) are in the convention of AFLW2000-3D's labels, so they can be compared
// with them directly: yaw positive when the subject turns to their own right (the nose moves
// toward the image's left edge), pitch positive when the head tilts up, roll positive when the
// head turns clockwise in the image (x toward y).
// The rotation from head to camera coordinates (x right, y down, z forward) is
//   camera_from_head = Rx(-pitch) * Ry(yaw) * Rz(roll),
// with the head frame x toward the image's right, y down and z into the head for a face that
// looks straight into the camera. That convention was chosen among the 16 sign and order
// combinations as the one under which the labelled landmarks of ../shared/data/aflw2000_dev
// are explained best by one rigid face (heed headpose fit reports the residual).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/headpose/landmarks.h"

namespace heed::headpose {

struct HeadAngles {
  double yaw_deg = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
};

Eigen::Matrix3d CameraFromHead(const HeadAngles& angles);
HeadAngles AnglesFromCameraFromHead(const Eigen::Matrix3d& camera_from_head);

// Pinhole intrinsics in pixels (no distortion: callers undistort the landmarks first).
struct CameraIntrinsics {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> distortion{};  // k1 k2 p1 p2 k3, OpenCV order
  // f = focal_factor * max(width, height), principal point at the image centre.
  static CameraIntrinsics Default(int width, int height, double focal_factor);
};

// Loads an OpenCV calibration YAML/XML (camera_matrix, distortion_coefficients; the names that
// OpenCV's calibration sample writes).
Result<CameraIntrinsics> LoadIntrinsics(const std::string& path);

// The landmark indices of the paper's four coplanar points: outer eye corners (36, 45) and the
// jaw angles (3, 13).
inline constexpr std::array<int, 4> kIppeLandmarks = {36, 45, 3, 13};

// A rigid 3D face (metres, head frame above) for the full solver and a planar template (metres,
// in the head's z = 0 plane) for the four-point IPPE solver, with the box mappings that put
// detector boxes into dlib's convention.
struct FaceModel {
  std::array<Eigen::Vector3d, kNumLandmarks> points{};
  std::array<Eigen::Vector2d, 4> ippe_template{};
  BoxMapping blazeface_mapping;
  KeypointBoxMapping blazeface_keypoint_mapping;  // used when valid
  BoxMapping crop_mapping;
  // Crop mode, second pass: the box from the first pass's landmarks (WithLandmarkKeypoints).
  KeypointBoxMapping crop_refine_mapping;
  std::string source;  // how the model was made
};

// The model shipped with heed (fitted on all of ../shared/data/aflw2000_dev, see
// docs/evaluation.md for the cross-validated figures).
const FaceModel& DefaultFaceModel();

Result<FaceModel> LoadFaceModel(const std::string& path);
Status SaveFaceModel(const FaceModel& model, const std::string& path);

enum class PoseSolver {
  kIppe4,  // the paper: cv::solvePnP(SOLVEPNP_IPPE) on the four coplanar points
  kFull,   // EPnP + multi-start Levenberg-Marquardt on all 68 landmarks of the 3D face
};
Result<PoseSolver> ParsePoseSolver(const std::string& name);
const char* PoseSolverName(PoseSolver solver);

// The landmarks the full solver uses.
const std::vector<int>& FullSolverLandmarks();

struct PoseEstimate {
  HeadAngles angles;
  Eigen::Matrix3d camera_from_head = Eigen::Matrix3d::Identity();
  Eigen::Vector3d head_in_camera_m = Eigen::Vector3d::Zero();
  double rms_reprojection_px = 0.0;
  double face_size_px = 0.0;  // outer eye-corner distance in the image
};

// Fails (kInvalidInput) when the landmarks are degenerate or the solver does not converge.
Result<PoseEstimate> SolvePose(const Landmarks& landmarks, const CameraIntrinsics& camera,
                               const FaceModel& model, PoseSolver solver);

// Fitting a FaceModel on labelled landmarks ---------------------------------------------------

struct LabelledLandmarks {
  Landmarks landmarks;
  HeadAngles label;
  int image_width = 0;  // for the default intrinsics of the IPPE template search
  int image_height = 0;
  double focal_factor = 1.0;
};

struct FaceFitOptions {
  double max_abs_yaw_deg = 60.0;        // samples beyond are not used (dlib's landmarks degrade)
  int iterations = 30;                  // alternating least squares rounds
  double eye_corner_distance_m = 0.09;  // sets the model's scale
  std::string Validate() const;
};

struct FaceFitSummary {
  FaceModel model;
  int samples_used = 0;
  double mean_residual = 0.0;  // mean landmark residual / eye-corner distance
  double depth_scale = 1.0;    // factor applied to the least-squares depth (see FitFaceModel)
};

// Fits the 3D face by alternating least squares under weak perspective with the labels'
// rotations held fixed, then the planar IPPE template as the best four-point plane for those
// samples (grid search on the yaw error). `base` supplies the box mappings.
Result<FaceFitSummary> FitFaceModel(const std::vector<LabelledLandmarks>& samples,
                                    const FaceFitOptions& options, const FaceModel& base);

}  // namespace heed::headpose
