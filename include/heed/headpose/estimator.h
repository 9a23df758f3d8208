// The head-pose stage per frame: find the head (BlazeFace, dlib HOG, or the whole image in crop
// mode), fit dlib's 68 landmarks in dlib's box convention, solve the pose.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "heed/core/status.h"
#include "heed/headpose/blazeface.h"
#include "heed/headpose/landmarks.h"
#include "heed/headpose/pose.h"

namespace cv {
class Mat;
}

namespace heed::headpose {

enum class HeadMode { kDetect, kCrop };
enum class DetectorKind { kBlazeFace, kHog };
Result<HeadMode> ParseHeadMode(const std::string& name);
Result<DetectorKind> ParseDetectorKind(const std::string& name);

struct HeadPoseOptions {
  HeadMode mode = HeadMode::kDetect;
  DetectorKind detector = DetectorKind::kBlazeFace;
  PoseSolver solver = PoseSolver::kFull;
  BlazeFaceOptions blazeface;
  // Default intrinsics when no calibration is given: f = factor * max(width, height). A head
  // crop is a small part of the camera's view, hence the longer focal length.
  double detect_focal_factor = 1.0;
  double crop_focal_factor = 4.0;
  bool clahe = false;         // contrast-limited histogram equalisation (IR input)
  int reuse_box_frames = 5;   // video: reuse the last box this many frames without a face
  int hog_max_side_px = 640;  // HOG: downscale larger images first
  // Crop mode: landmark passes after the first, each in a box placed from the previous pass's
  // landmarks (3 was best on aflw2000_dev crops: 10.8, 9.4, 8.8 deg yaw MAE for 1-3 passes,
  // worse beyond).
  int crop_refine_passes = 3;
  std::string Validate() const;
};

struct FrameResult {
  bool ok = false;
  std::string failure;  // why there is no pose ("no face", "unreadable image", ...)
  HeadAngles angles;    // camera frame, AFLW convention (pose.h)
  PoseEstimate pose;
  double confidence = 0.0;     // detector score x landmark fit quality, 0..1
  bool box_reused = false;     // video: the face was searched in the last frame's box
  FaceBox box;                 // the box given to the landmark model (dlib convention)
  bool has_landmarks = false;  // landmarks were fitted (even if the pose then failed)
  Landmarks landmarks{};
  double detector_score = 0.0;
};

// One per thread: holds the detector network. The landmark model and face model are shared.
class HeadPoseEstimator {
 public:
  static Result<std::unique_ptr<HeadPoseEstimator>> Create(
      const HeadPoseOptions& options, std::shared_ptr<const LandmarkModel> landmarks,
      const FaceModel& face_model);
  ~HeadPoseEstimator();

  // One image (BGR, BGRA or grayscale). `camera` overrides the default intrinsics.
  FrameResult Process(const cv::Mat& image, const CameraIntrinsics* camera = nullptr);
  // The first half of Process: the box and the landmarks, no pose (has_landmarks says whether
  // they were found; ok stays false).
  FrameResult Locate(const cv::Mat& image);
  // Forgets the previous frame's box (a new video or image folder).
  void Reset();

 private:
  HeadPoseEstimator();
  std::vector<FaceBox> DetectHog(const cv::Mat& gray);  // downscaled to hog_max_side_px
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace heed::headpose
