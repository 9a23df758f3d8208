// Face boxes in dlib's convention, dlib's HOG face detector and its 68-point shape predictor.
//
// dlib's predictor (shape_predictor_68_face_landmarks.dat, iBUG 300-W) was trained on boxes
// from dlib's own HOG detector: square, roughly from the eyebrows to the chin. Boxes from other
// sources (BlazeFace, a head crop) are mapped to that convention first with a BoxMapping whose
// offsets and scale were fitted on labelled faces (see FitBoxMapping).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/headpose/face_box.h"

namespace cv {
class Mat;
}

namespace heed::headpose {

inline constexpr int kNumLandmarks = 68;
using Landmarks = std::array<Point2, kNumLandmarks>;

// dlib box = square of side scale * source width, centred at
// (cx + dx * source width, cy + dy * source height).
struct BoxMapping {
  double dx = 0.0;
  double dy = 0.0;
  double scale = 1.0;
  FaceBox Apply(const FaceBox& source) const;
};

// A better mapping for BlazeFace boxes: the dlib box's offset and size (relative to the BlazeFace
// box width) as linear functions of BlazeFace's six key points (relative to the box), so the box
// follows the face as it turns. Falls back to `fallback` without key points.
struct KeypointBoxMapping {
  static constexpr int kFeatures = 13;                  // 1 and six (x, y) key points
  std::array<std::array<double, kFeatures>, 3> coef{};  // rows: dx, dy, scale
  bool valid = false;
  BoxMapping fallback;
  FaceBox Apply(const FaceBox& source) const;
};

// Ridge least squares on pairs of BlazeFace boxes (with key points) and dlib HOG boxes.
KeypointBoxMapping FitKeypointBoxMapping(const std::vector<FaceBox>& source,
                                         const std::vector<FaceBox>& target);

// Six BlazeFace-like key points from 68 landmarks (eye centres, nose tip, mouth centre, the
// jaw ends next to the ears), set on `box` so that a KeypointBoxMapping can refine it.
struct FaceBox;
FaceBox WithLandmarkKeypoints(const FaceBox& box, const std::array<Point2, 68>& landmarks);

// Median offset and scale that map `source` boxes onto `target` (dlib HOG) boxes of the same
// faces. Needs at least one pair.
BoxMapping FitBoxMapping(const std::vector<FaceBox>& source, const std::vector<FaceBox>& target);

std::string DefaultShapePredictorPath();

class LandmarkModel {
 public:
  // Loads the predictor (about 1 s for the 100 MB file).
  static Result<std::shared_ptr<const LandmarkModel>> Load(const std::string& path);
  ~LandmarkModel();
  // 68 landmarks inside `box` (dlib convention) of an 8-bit grayscale image, the same as
  // dlib::shape_predictor's (bit for bit). `max_levels` >= 0 stops the cascade after that many
  // of its levels (a coarser, cheaper fit). Thread-safe.
  Landmarks Fit(const cv::Mat& gray, const FaceBox& box, int max_levels = -1) const;
  int cascade_levels() const;  // 15 for dlib's 68-point model

 private:
  struct Impl;
  explicit LandmarkModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// dlib's HOG + linear SVM frontal face detector. One per thread (not thread-safe).
class HogFaceDetector {
 public:
  // `upsample` doubles the image that many times first (finds faces smaller than 80 px).
  explicit HogFaceDetector(int upsample = 0);
  ~HogFaceDetector();
  HogFaceDetector(const HogFaceDetector&) = delete;
  HogFaceDetector& operator=(const HogFaceDetector&) = delete;
  std::vector<FaceBox> Detect(const cv::Mat& gray);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace heed::headpose
