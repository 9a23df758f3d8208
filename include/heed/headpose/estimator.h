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
  // landmarks (crop_refine_mapping). Fixed (crop_refine_auto false): exactly
  // crop_refine_passes of them (3 was best on aflw2000_dev crops: 10.8, 9.4, 8.8 deg yaw MAE
  // for 1-3 passes, worse beyond). Auto: up to crop_refine_passes, each only while the box the
  // landmarks propose differs from the one they were fitted in by at least
  // crop_refine_min_shift (BoxShift).
  int crop_refine_passes = 3;
  bool crop_refine_auto = false;
  double crop_refine_min_shift = 0.03;
  // Cascade levels (of the predictor's 15) of the passes that only place the next box; the
  // final landmarks always come from the whole cascade. 0 = the whole cascade everywhere.
  int crop_coarse_levels = 0;
  std::string Validate() const;
};

// The refinement decision of crop mode: how far the box proposed from a pass's landmarks is from
// the box they were fitted in (largest of the centre's x and y offsets and the size change,
// relative to the fitted box's width), and whether that calls for another pass.
double BoxShift(const FaceBox& fitted_in, const FaceBox& proposed);
bool NeedsRefinement(const FaceBox& fitted_in, const FaceBox& proposed, double min_shift);

// `--refine auto|N`: auto (at most `max_auto` passes) or exactly N (0..10).
Status ParseRefine(const std::string& text, HeadPoseOptions* options, int max_auto = 3);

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
  int landmark_fits = 0;  // predictor runs for this frame (coarse ones included)
  int refinements = 0;    // crop mode: boxes re-placed from landmarks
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
