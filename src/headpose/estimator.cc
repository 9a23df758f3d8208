#include "heed/headpose/estimator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace heed::headpose {

Result<HeadMode> ParseHeadMode(const std::string& name) {
  if (name == "detect") return HeadMode::kDetect;
  if (name == "crop") return HeadMode::kCrop;
  return InvalidInput("unknown mode '" + name + "' (expected detect or crop)");
}

Result<DetectorKind> ParseDetectorKind(const std::string& name) {
  if (name == "blazeface") return DetectorKind::kBlazeFace;
  if (name == "hog") return DetectorKind::kHog;
  return InvalidInput("unknown detector '" + name + "' (expected blazeface or hog)");
}

std::string HeadPoseOptions::Validate() const {
  if (std::string e = blazeface.Validate(); !e.empty()) return "blazeface: " + e;
  if (!(detect_focal_factor > 0) || !(crop_focal_factor > 0)) return "focal factors must be > 0";
  if (reuse_box_frames < 0) return "reuse_box_frames must be >= 0";
  if (hog_max_side_px < 64) return "hog_max_side_px must be >= 64";
  if (crop_refine_passes < 0 || crop_refine_passes > 10) return "crop_refine_passes must be 0..10";
  if (!(crop_refine_min_shift >= 0) || !std::isfinite(crop_refine_min_shift)) {
    return "crop_refine_min_shift must be >= 0";
  }
  if (crop_coarse_levels < 0 || crop_coarse_levels > 1000) return "crop_coarse_levels must be >= 0";
  return {};
}

double BoxShift(const FaceBox& a, const FaceBox& b) {
  if (!(a.w > 0)) return std::numeric_limits<double>::infinity();
  return std::max({std::abs(b.cx - a.cx), std::abs(b.cy - a.cy), std::abs(b.w - a.w)}) / a.w;
}

bool NeedsRefinement(const FaceBox& fitted_in, const FaceBox& proposed, double min_shift) {
  return !(BoxShift(fitted_in, proposed) < min_shift);
}

Status ParseRefine(const std::string& text, HeadPoseOptions* o, int max_auto) {
  if (text == "auto") {
    o->crop_refine_auto = true;
    o->crop_refine_passes = max_auto;
    return {};
  }
  if (text.size() == 1 && text[0] >= '0' && text[0] <= '9') {
    o->crop_refine_auto = false;
    o->crop_refine_passes = text[0] - '0';
    return {};
  }
  return InvalidInput("--refine: expected auto or a number of passes 0..9, got '" + text + "'");
}

struct HeadPoseEstimator::Impl {
  HeadPoseOptions options;
  std::shared_ptr<const LandmarkModel> landmarks;
  FaceModel face;
  std::unique_ptr<BlazeFaceDetector> blazeface;
  std::unique_ptr<HogFaceDetector> hog;
  cv::Ptr<cv::CLAHE> clahe;
  std::optional<FaceBox> last_box;  // dlib convention
  int frames_since_face = 0;
};

HeadPoseEstimator::HeadPoseEstimator() : impl_(std::make_unique<Impl>()) {}
HeadPoseEstimator::~HeadPoseEstimator() = default;

Result<std::unique_ptr<HeadPoseEstimator>> HeadPoseEstimator::Create(
    const HeadPoseOptions& options, std::shared_ptr<const LandmarkModel> landmarks,
    const FaceModel& face_model) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("headpose: " + e);
  if (!landmarks) return InvalidInput("headpose: no landmark model");
  std::unique_ptr<HeadPoseEstimator> est(new HeadPoseEstimator());
  est->impl_->options = options;
  est->impl_->landmarks = std::move(landmarks);
  est->impl_->face = face_model;
  if (options.mode == HeadMode::kDetect) {
    if (options.detector == DetectorKind::kBlazeFace) {
      auto bf = BlazeFaceDetector::Create(options.blazeface);
      if (!bf.ok()) return bf.status();
      est->impl_->blazeface = std::move(*bf);
    } else {
      est->impl_->hog = std::make_unique<HogFaceDetector>(0);
    }
  }
  if (options.clahe) est->impl_->clahe = cv::createCLAHE(2.0, cv::Size(8, 8));
  return est;
}

void HeadPoseEstimator::Reset() {
  impl_->last_box.reset();
  impl_->frames_since_face = 0;
}

namespace {
cv::Mat ToGray(const cv::Mat& image) {
  if (image.channels() == 1) {
    if (image.depth() == CV_8U) return image;
    cv::Mat g;
    cv::normalize(image, g, 0, 255, cv::NORM_MINMAX, CV_8U);
    return g;
  }
  cv::Mat g;
  cv::cvtColor(image, g, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}
}  // namespace

std::vector<FaceBox> HeadPoseEstimator::DetectHog(const cv::Mat& gray) {
  Impl& s = *impl_;
  const int side = std::max(gray.cols, gray.rows);
  double f = 1.0;
  cv::Mat small = gray;
  if (side > s.options.hog_max_side_px) {
    f = static_cast<double>(s.options.hog_max_side_px) / side;
    cv::resize(gray, small, cv::Size(), f, f, cv::INTER_AREA);
  }
  std::vector<FaceBox> faces = s.hog->Detect(small);
  for (FaceBox& b : faces) {
    b.cx /= f;
    b.cy /= f;
    b.w /= f;
    b.h /= f;
  }
  return faces;
}

FrameResult HeadPoseEstimator::Locate(const cv::Mat& image) {
  Impl& s = *impl_;
  FrameResult r;
  if (image.empty()) {
    r.failure = "empty image";
    return r;
  }
  cv::Mat gray = ToGray(image);
  if (s.clahe) {
    cv::Mat eq;
    s.clahe->apply(gray, eq);
    gray = eq;
  }
  double score = 1.0;
  if (s.options.mode == HeadMode::kCrop) {
    FaceBox whole;
    whole.cx = image.cols / 2.0;
    whole.cy = image.rows / 2.0;
    whole.w = image.cols;
    whole.h = image.rows;
    whole.score = 1.0;
    r.box = s.face.crop_mapping.Apply(whole);
  } else {
    std::vector<FaceBox> faces;
    if (s.blazeface) {
      if (s.clahe) {
        cv::Mat bgr;
        cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
        faces = s.blazeface->Detect(bgr);
      } else {
        faces = s.blazeface->Detect(image);
      }
    } else {
      faces = DetectHog(gray);
    }
    int k = PickMainFace(faces, image.cols, image.rows);
    if (k < 0 && s.blazeface && s.last_box && s.frames_since_face < s.options.reuse_box_frames) {
      // Search again in the region of the last face, where the face appears larger.
      const FaceBox& b = *s.last_box;
      const cv::Rect region = cv::Rect(static_cast<int>(b.cx - b.w), static_cast<int>(b.cy - b.h),
                                       static_cast<int>(2 * b.w), static_cast<int>(2 * b.h)) &
                              cv::Rect(0, 0, image.cols, image.rows);
      if (region.width > 16 && region.height > 16) {
        std::vector<FaceBox> local = s.blazeface->Detect(image(region));
        const int j = PickMainFace(local, region.width, region.height);
        if (j >= 0) {
          FaceBox f = local[j];
          f.cx += region.x;
          f.cy += region.y;
          for (Point2& p : f.keypoints) {
            p.x += region.x;
            p.y += region.y;
          }
          faces = {f};
          k = 0;
          r.box_reused = true;
        }
      }
    }
    if (k >= 0) {
      score = faces[k].score;
      r.box = s.blazeface ? s.face.blazeface_keypoint_mapping.Apply(faces[k]) : faces[k];
      s.last_box = r.box;
      s.frames_since_face = 0;
    } else if (s.last_box && s.frames_since_face < s.options.reuse_box_frames) {
      ++s.frames_since_face;
      r.box = *s.last_box;
      r.box_reused = true;
      score = 0.5;
    } else {
      ++s.frames_since_face;
      r.failure = "no face";
      return r;
    }
  }
  if (s.options.mode == HeadMode::kCrop && s.face.crop_refine_mapping.valid) {
    // Passes, each in a box placed from the previous pass's landmarks: a fixed number, or
    // (auto) until the landmarks agree with the box they were fitted in. Passes that only place
    // the next box may stop the cascade early; the final landmarks use all of it.
    const HeadPoseOptions& o = s.options;
    const int full = s.landmarks->cascade_levels();
    const int coarse = o.crop_coarse_levels > 0 ? std::min(o.crop_coarse_levels, full) : full;
    for (;;) {
      const bool final_known = !o.crop_refine_auto && r.refinements == o.crop_refine_passes;
      const int levels = final_known ? full : coarse;
      r.landmarks = s.landmarks->Fit(gray, r.box, levels);
      ++r.landmark_fits;
      if (final_known) break;
      bool stop = r.refinements == o.crop_refine_passes;
      FaceBox next;
      if (!stop) {
        next = s.face.crop_refine_mapping.Apply(WithLandmarkKeypoints(r.box, r.landmarks));
        stop = o.crop_refine_auto && !NeedsRefinement(r.box, next, o.crop_refine_min_shift);
      }
      if (stop) {
        if (levels < full) {
          r.landmarks = s.landmarks->Fit(gray, r.box, full);
          ++r.landmark_fits;
        }
        break;
      }
      r.box = next;
      ++r.refinements;
    }
  } else {
    r.landmarks = s.landmarks->Fit(gray, r.box);
    r.landmark_fits = 1;
  }
  r.has_landmarks = true;
  r.detector_score = score;
  return r;
}

FrameResult HeadPoseEstimator::Process(const cv::Mat& image, const CameraIntrinsics* camera) {
  const Impl& s = *impl_;
  FrameResult r = Locate(image);
  if (!r.has_landmarks) return r;
  const CameraIntrinsics k = camera != nullptr
                                 ? *camera
                                 : CameraIntrinsics::Default(image.cols, image.rows,
                                                             s.options.mode == HeadMode::kCrop
                                                                 ? s.options.crop_focal_factor
                                                                 : s.options.detect_focal_factor);
  auto pose = SolvePose(r.landmarks, k, s.face, s.options.solver);
  if (!pose.ok()) {
    r.failure = pose.status().message();
    return r;
  }
  r.pose = *pose;
  r.angles = pose->angles;
  // Fit quality: reprojection error relative to the face's size in the image.
  const double rel = pose->rms_reprojection_px / std::max(1.0, pose->face_size_px);
  r.confidence = std::clamp(r.detector_score, 0.0, 1.0) * std::exp(-rel / 0.1);
  r.ok = true;
  return r;
}

}  // namespace heed::headpose
