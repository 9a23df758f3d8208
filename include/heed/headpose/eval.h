// Measuring the head-pose stage on labelled faces (e.g. ../shared/data/aflw2000_dev), and
// fitting heed's face model on them.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/headpose/estimator.h"

namespace heed::headpose {

struct PoseLabel {
  std::string image;  // file name in the images folder, with or without extension
  HeadAngles angles;
};

// A CSV with columns image,pitch_deg,yaw_deg,roll_deg (by name; CRLF line ends accepted).
Result<std::vector<PoseLabel>> LoadPoseLabels(const std::string& path);

// The image file for a label: DIR/NAME if it exists, else DIR/NAME.jpg, .png, .jpeg.
std::string ResolveImage(const std::string& dir, const std::string& name);

using EvalProgress = std::function<void(size_t done, size_t total)>;

struct HeadPoseEvalOptions {
  HeadPoseOptions headpose;
  // k-fold cross-validation of the face model (3D face and IPPE template): each fold is
  // scored with a model fitted on the other folds' labels. 0 = score with the given model.
  int folds = 2;
  double bin_deg = 15.0;
  int threads = 2;
  FaceFitOptions fit;
  std::string Validate() const;
};

struct ErrorGroup {
  int samples = 0;
  int detected = 0;  // a face was found and a pose solved
  double detection_rate = 0.0;
  double yaw_mae_deg = 0.0;  // over detected samples
  double pitch_mae_deg = 0.0;
  double roll_mae_deg = 0.0;
};

struct EvalBin {
  double lo_deg = 0.0;
  double hi_deg = 0.0;
  ErrorGroup errors;
};

struct EvalImage {
  std::string image;
  HeadAngles label;
  bool detected = false;
  std::string failure;
  HeadAngles estimate;
  double confidence = 0.0;
};

struct HeadPoseEvalSummary {
  ErrorGroup abs_yaw_le_45;
  ErrorGroup all;
  std::vector<EvalBin> bins;
  std::vector<EvalImage> images;
  int folds = 0;
  std::string mode, solver, detector, model_source;
  double seconds = 0.0;
  double mean_landmark_fits = 0.0;  // predictor runs per image with landmarks
};

// Unreadable images count as samples without a face (their failure says why).
Result<HeadPoseEvalSummary> EvaluateHeadPose(const std::vector<PoseLabel>& labels,
                                             const std::string& images_dir,
                                             const HeadPoseEvalOptions& options,
                                             std::shared_ptr<const LandmarkModel> landmarks,
                                             const FaceModel& model,
                                             const EvalProgress& progress = nullptr);

nlohmann::json EvalToJson(const HeadPoseEvalSummary& summary);
std::string FormatEvalTable(const HeadPoseEvalSummary& summary);

struct FitOnLabelsSummary {
  FaceModel model;
  int blazeface_pairs = 0;  // BlazeFace/HOG box pairs behind the BlazeFace mapping
  int crop_pairs = 0;       // crops where HOG found the face, behind the crop mapping
  FaceFitSummary fit;
};

// Fits the box mappings (dlib HOG boxes against BlazeFace boxes on `images_dir` and against
// whole crops on `crops_dir`; labels are not used) and then the face model on the landmarks of
// both folders with the labels.
Result<FitOnLabelsSummary> FitFaceModelOnLabels(const std::vector<PoseLabel>& labels,
                                                const std::string& images_dir,
                                                const std::string& crops_dir,
                                                std::shared_ptr<const LandmarkModel> landmarks,
                                                const FaceFitOptions& options, int threads,
                                                const EvalProgress& progress = nullptr);

// Landmarks of every labelled image under `options` (the shared first stage of evaluation and
// fitting). Entries without a face have ok == false.
struct LandmarkSample {
  bool ok = false;
  std::string failure;
  LabelledLandmarks sample;
  double score = 0.0;
  int landmark_fits = 0;  // predictor runs (FrameResult::landmark_fits)
};
std::vector<LandmarkSample> ComputeLandmarks(const std::vector<PoseLabel>& labels,
                                             const std::string& images_dir,
                                             const HeadPoseOptions& options,
                                             std::shared_ptr<const LandmarkModel> landmarks,
                                             const FaceModel& model, int threads,
                                             const EvalProgress& progress);

}  // namespace heed::headpose
