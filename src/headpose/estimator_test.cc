// The head-pose stage on real faces (../shared/data/aflw2000_dev; required: fails when absent).
#include "heed/headpose/estimator.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "heed/headpose/eval.h"
#include "heed/headpose/sequence.h"
#include "src/testing/test_util.h"

namespace heed::headpose {
namespace {

const std::string kData = std::string(HEED_SOURCE_DIR) + "/../shared/data/aflw2000_dev";

std::shared_ptr<const LandmarkModel> Landmarks68() {
  static const std::shared_ptr<const LandmarkModel> model = [] {
    auto m = LandmarkModel::Load(DefaultShapePredictorPath());
    return m.ok() ? *m : nullptr;
  }();
  return model;
}

class RealFaces : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::is_directory(kData))
        << "the AFLW2000 data in ../shared/data/aflw2000_dev is missing";
    ASSERT_NE(Landmarks68(), nullptr)
        << DefaultShapePredictorPath() << " is missing (libdlib-data)";
  }
};

// A face turned to the subject's own left (label yaw < 0) gives positive vehicle-frame yaw for
// a camera facing the driver, and the other way round.
TEST_F(RealFaces, SignConventionInTheVehicleFrame) {
  auto est = HeadPoseEstimator::Create({}, Landmarks68(), DefaultFaceModel());
  ASSERT_TRUE(est.ok()) << est.status().message();
  const std::pair<const char*, double> faces[] = {
      {"image00067", -19.3}, {"image00020", 22.0}, {"image00078", 40.8}, {"image00306", -41.2}};
  for (const auto& [name, label_yaw] : faces) {
    const cv::Mat img = cv::imread(kData + "/images/" + name + ".jpg");
    ASSERT_FALSE(img.empty()) << name;
    const FrameResult r = (*est)->Process(img);
    ASSERT_TRUE(r.ok) << name << ": " << r.failure;
    const VehicleAngles v = ToVehicleFrame(r.pose.camera_from_head, {});
    EXPECT_EQ(v.yaw_deg > 0, label_yaw < 0) << name << " vehicle yaw " << v.yaw_deg;
    EXPECT_NEAR(r.angles.yaw_deg, label_yaw, 15.0) << name;
    EXPECT_GT(r.confidence, 0.3) << name;
  }
}

TEST_F(RealFaces, NoFaceAndEmptyImagesGiveAReasonNotACrash) {
  for (HeadMode mode : {HeadMode::kDetect, HeadMode::kCrop}) {
    HeadPoseOptions o;
    o.mode = mode;
    auto est = HeadPoseEstimator::Create(o, Landmarks68(), DefaultFaceModel());
    ASSERT_TRUE(est.ok());
    const FrameResult empty = (*est)->Process(cv::Mat());
    EXPECT_FALSE(empty.ok);
    EXPECT_EQ(empty.failure, "empty image");
  }
  auto est = HeadPoseEstimator::Create({}, Landmarks68(), DefaultFaceModel());
  const cv::Mat flat(300, 300, CV_8UC3, cv::Scalar(90, 120, 150));
  const FrameResult r = (*est)->Process(flat);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failure, "no face");
  EXPECT_EQ(r.confidence, 0.0);
}

TEST_F(RealFaces, VideoReusesTheLastBoxForAFewFrames) {
  HeadPoseOptions o;
  o.reuse_box_frames = 2;
  auto est = HeadPoseEstimator::Create(o, Landmarks68(), DefaultFaceModel());
  const cv::Mat face = cv::imread(kData + "/images/image00057.jpg");
  ASSERT_FALSE(face.empty());
  cv::Mat hidden = face.clone();
  hidden.setTo(cv::Scalar::all(0));  // the camera is blinded: no face anywhere
  ASSERT_TRUE((*est)->Process(face).ok);
  const FrameResult a = (*est)->Process(hidden);
  EXPECT_TRUE(a.box_reused);
  EXPECT_TRUE(a.has_landmarks);
  (*est)->Process(hidden);
  const FrameResult c = (*est)->Process(hidden);  // the third frame without a face: given up
  EXPECT_FALSE(c.ok);
  EXPECT_EQ(c.failure, "no face");
}

TEST_F(RealFaces, GrayscaleInfraredStyleInputWorks) {
  HeadPoseOptions o;
  o.clahe = true;
  auto est = HeadPoseEstimator::Create(o, Landmarks68(), DefaultFaceModel());
  const cv::Mat gray = cv::imread(kData + "/images/image00057.jpg", cv::IMREAD_GRAYSCALE);
  const FrameResult r = (*est)->Process(gray);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_NEAR(r.angles.yaw_deg, -4.6, 8.0);
}

// Golden evaluation on a fixed subset: every 6th labelled face within +-45 deg yaw, detect
// mode, the built-in model (fitted on the whole split, so this checks for regressions, not
// generalisation: docs/evaluation.md has the cross-validated figures).
TEST_F(RealFaces, GoldenEvaluationOnAFixedSubset) {
  auto labels = LoadPoseLabels(kData + "/labels.csv");
  ASSERT_TRUE(labels.ok()) << labels.status().message();
  ASSERT_EQ(labels->size(), 416u);
  std::vector<PoseLabel> subset;
  for (size_t i = 0; i < labels->size(); ++i) {
    if (std::abs((*labels)[i].angles.yaw_deg) <= 45 && i % 6 == 0) subset.push_back((*labels)[i]);
  }
  ASSERT_GE(subset.size(), 30u);
  HeadPoseEvalOptions o;
  o.folds = 0;
  for (PoseSolver solver : {PoseSolver::kFull, PoseSolver::kIppe4}) {
    o.headpose.solver = solver;
    auto s = EvaluateHeadPose(subset, kData + "/images", o, Landmarks68(), DefaultFaceModel());
    ASSERT_TRUE(s.ok()) << s.status().message();
    EXPECT_EQ(s->abs_yaw_le_45.samples, static_cast<int>(subset.size()));
    EXPECT_GE(s->abs_yaw_le_45.detection_rate, 0.95);
    if (solver == PoseSolver::kFull) {
      EXPECT_LT(s->abs_yaw_le_45.yaw_mae_deg, 6.0);
      EXPECT_LT(s->abs_yaw_le_45.pitch_mae_deg, 9.0);
    } else {
      EXPECT_LT(s->abs_yaw_le_45.yaw_mae_deg, 14.0);
    }
  }
}

// A video file (MJPEG in AVI, which OpenCV writes without external codecs): one row per frame,
// times from the container's frame rate, the same pose as from the image.
TEST_F(RealFaces, VideoFileInput) {
  testing::ScratchDir dir;
  const cv::Mat face = cv::imread(kData + "/images/image00067.jpg");
  ASSERT_FALSE(face.empty());
  const std::string path = dir.Sub("drive.avi");
  {
    cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0, face.size());
    ASSERT_TRUE(w.isOpened()) << "OpenCV cannot write MJPEG AVI here";
    for (int i = 0; i < 6; ++i) w.write(face);
  }
  SequenceOptions o;
  auto s = ProcessSequence(path, o, Landmarks68(), DefaultFaceModel());
  ASSERT_TRUE(s.ok()) << s.status().message();
  ASSERT_EQ(s->rows.size(), 6u);
  EXPECT_EQ(s->with_face, 6u);
  EXPECT_NEAR(s->rows[3].t, 3.0 / 15.0, 1e-3);
  EXPECT_GT(s->rows[0].angles.yaw_deg, 5.0);  // label yaw -19.3: turned to the subject's left
  // A file that is neither an image nor a video.
  const std::string junk = dir.Write("junk.mp4", "not a video");
  auto bad = ProcessSequence(junk, o, Landmarks68(), DefaultFaceModel());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("junk.mp4"), std::string::npos);
}

// Neutral offset calibrated from ego.csv: the median yaw while driving straight is removed.
TEST_F(RealFaces, NeutralYawCalibratedFromEgo) {
  testing::ScratchDir dir;
  std::filesystem::create_directories(dir.Sub("cam"));
  for (int i = 0; i < 40; ++i) {
    std::filesystem::copy_file(kData + "/images/image00067.jpg",
                               dir.Sub(fmt::format("cam/{:03d}.jpg", i)));
  }
  std::string ego = "t,x_m,y_m,heading_rad,speed_mps\n";
  for (int i = 0; i <= 50; ++i) ego += fmt::format("{:.1f},{:.1f},0,0,10\n", i * 0.1, i * 1.0);
  SequenceOptions o;
  o.fps = 10;
  o.ego_path = dir.Write("ego.csv", ego);
  o.vehicle.neutral_yaw_deg = std::nan("");
  auto s = ProcessSequence(dir.Sub("cam"), o, Landmarks68(), DefaultFaceModel());
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_TRUE(s->neutral_calibrated);
  EXPECT_GT(s->neutral_yaw_deg, 5.0);
  EXPECT_NEAR(s->rows[10].angles.yaw_deg, 0.0, 1e-6);  // every frame is the same face
}

TEST(Intrinsics, LoadsOpenCvCalibrationAndRejectsBadFiles) {
  testing::ScratchDir dir;
  const std::string good =
      dir.Write("cam.yaml",
                "%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n"
                "  dt: d\n  data: [ 800., 0., 320., 0., 810., 240., 0., 0., 1. ]\n"
                "distortion_coefficients: !!opencv-matrix\n  rows: 1\n  cols: 5\n"
                "  dt: d\n  data: [ -0.1, 0.01, 0., 0., 0. ]\n");
  auto k = LoadIntrinsics(good);
  ASSERT_TRUE(k.ok()) << k.status().message();
  EXPECT_DOUBLE_EQ(k->fx, 800.0);
  EXPECT_DOUBLE_EQ(k->fy, 810.0);
  EXPECT_DOUBLE_EQ(k->cy, 240.0);
  EXPECT_DOUBLE_EQ(k->distortion[0], -0.1);
  auto missing = LoadIntrinsics(dir.Write("m.yaml", "%YAML:1.0\nfoo: 1\n"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("camera_matrix"), std::string::npos);
  EXPECT_FALSE(LoadIntrinsics(dir.Sub("none.yaml")).ok());
  EXPECT_FALSE(LoadIntrinsics(dir.Write("junk.yaml", "%YAML:1.0\n: : [\n")).ok());
}

TEST(PoseLabels, badarg) {
  testing::ScratchDir dir;
  auto missing = LoadPoseLabels(dir.Write("a.csv", "image,pitch_deg,yaw_deg\nx,1,2\n"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("roll_deg"), std::string::npos);
  auto text = LoadPoseLabels(dir.Write("b.csv", "image,pitch_deg,yaw_deg,roll_deg\nx,1,abc,2\n"));
  ASSERT_FALSE(text.ok());
  EXPECT_NE(text.status().message().find(":2"), std::string::npos) << text.status().message();
  EXPECT_FALSE(LoadPoseLabels(dir.Write("c.csv", "image,pitch_deg,yaw_deg,roll_deg\n")).ok());
  EXPECT_FALSE(
      LoadPoseLabels(dir.Write("d.csv", "image,pitch_deg,yaw_deg,roll_deg\nx,1,nan,2\n")).ok());
  EXPECT_FALSE(LoadPoseLabels(dir.Sub("none.csv")).ok());
  // CRLF line ends as in aflw2000_dev/labels.csv.
  auto crlf = LoadPoseLabels(dir.Write("e.csv", "image,pitch_deg,yaw_deg,roll_deg\r\nx,1,2,3\r\n"));
  ASSERT_TRUE(crlf.ok()) << crlf.status().message();
  EXPECT_EQ((*crlf)[0].image, "x");
  EXPECT_DOUBLE_EQ((*crlf)[0].angles.roll_deg, 3.0);
}

TEST_F(RealFaces, SequenceBadInput) {
  testing::ScratchDir dir;
  std::filesystem::create_directories(dir.Sub("empty"));
  SequenceOptions o;
  auto empty = ProcessSequence(dir.Sub("empty"), o, Landmarks68(), DefaultFaceModel());
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("no images"), std::string::npos);
  EXPECT_FALSE(ProcessSequence(dir.Sub("nothing"), o, Landmarks68(), DefaultFaceModel()).ok());
  // A corrupt image and a real one: the corrupt one is a row without a face, not a crash.
  dir.Write("seq/000.jpg", "this is not a jpeg");
  std::filesystem::copy_file(kData + "/images/image00057.jpg", dir.Sub("seq/001.jpg"));
  o.fps = 10;
  auto s = ProcessSequence(dir.Sub("seq"), o, Landmarks68(), DefaultFaceModel());
  ASSERT_TRUE(s.ok()) << s.status().message();
  ASSERT_EQ(s->rows.size(), 2u);
  EXPECT_FALSE(s->rows[0].ok);
  EXPECT_EQ(s->rows[0].failure, "unreadable image");
  EXPECT_TRUE(s->rows[1].ok);
  EXPECT_DOUBLE_EQ(s->rows[1].t, 0.1);
  EXPECT_EQ(s->unreadable, 1u);
  // Times that do not increase.
  o.fps = 0;
  o.times_path = dir.Write("times.csv", "t\n1.0\n1.0\n");
  auto dup = ProcessSequence(dir.Sub("seq"), o, Landmarks68(), DefaultFaceModel());
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("times.csv:3"), std::string::npos)
      << dup.status().message();
  o.times_path = dir.Write("times1.csv", "t\n1.0\n");
  EXPECT_FALSE(ProcessSequence(dir.Sub("seq"), o, Landmarks68(), DefaultFaceModel()).ok());
}

// The refinement decision of crop mode on known boxes: another pass only when the box proposed
// from the landmarks is at least min_shift (of the fitted box's width) away in x, y or size.
TEST(CropRefinement, DecisionOnKnownBoxes) {
  const FaceBox fitted{60, 60, 100, 100, 1.0, {}};
  FaceBox p = fitted;
  EXPECT_DOUBLE_EQ(BoxShift(fitted, p), 0.0);
  EXPECT_FALSE(NeedsRefinement(fitted, p, 0.03));
  p.cx = 62;  // 2 % of the width: settled
  EXPECT_NEAR(BoxShift(fitted, p), 0.02, 1e-12);
  EXPECT_FALSE(NeedsRefinement(fitted, p, 0.03));
  p.cx = 65;  // 5 %: off
  EXPECT_TRUE(NeedsRefinement(fitted, p, 0.03));
  p = fitted;
  p.cy = 56.5;  // 3.5 % up
  EXPECT_TRUE(NeedsRefinement(fitted, p, 0.03));
  EXPECT_FALSE(NeedsRefinement(fitted, p, 0.04));
  p = fitted;
  p.w = p.h = 104;  // 4 % larger
  EXPECT_NEAR(BoxShift(fitted, p), 0.04, 1e-12);
  EXPECT_TRUE(NeedsRefinement(fitted, p, 0.03));
  p.w = p.h = 98;  // 2 % smaller
  EXPECT_FALSE(NeedsRefinement(fitted, p, 0.03));
  EXPECT_TRUE(NeedsRefinement(fitted, p, 0.0));  // threshold 0: always refine
  FaceBox empty = fitted;
  empty.w = 0;
  EXPECT_TRUE(NeedsRefinement(empty, p, 0.03));  // a degenerate box is never settled
}

TEST(CropRefinement, ParseRefine) {
  HeadPoseOptions o;
  ASSERT_TRUE(ParseRefine("2", &o).ok());
  EXPECT_FALSE(o.crop_refine_auto);
  EXPECT_EQ(o.crop_refine_passes, 2);
  ASSERT_TRUE(ParseRefine("auto", &o).ok());
  EXPECT_TRUE(o.crop_refine_auto);
  EXPECT_EQ(o.crop_refine_passes, 3);
  EXPECT_FALSE(ParseRefine("12", &o).ok());
  EXPECT_FALSE(ParseRefine("-1", &o).ok());
  EXPECT_FALSE(ParseRefine("", &o).ok());
}

// On real crops: auto refines while the box moves, stops when it settles, and its landmarks are
// those of the fixed number of passes it ended up using.
TEST_F(RealFaces, AutoRefinementOnCrops) {
  HeadPoseOptions autoo;
  autoo.mode = HeadMode::kCrop;
  autoo.crop_refine_auto = true;
  autoo.crop_refine_min_shift = 0.05;
  auto est = HeadPoseEstimator::Create(autoo, Landmarks68(), DefaultFaceModel());
  ASSERT_TRUE(est.ok()) << est.status().message();
  int fewer = 0;
  for (const char* name : {"image00020", "image00057", "image00067", "image00074"}) {
    const std::string file = kData + "/crops/" + name + ".jpg";
    const cv::Mat crop = cv::imread(file);
    if (crop.empty()) continue;
    const FrameResult a = (*est)->Locate(crop);
    ASSERT_TRUE(a.has_landmarks) << file;
    EXPECT_LE(a.refinements, 3);
    EXPECT_EQ(a.landmark_fits, a.refinements + 1);
    fewer += a.refinements < 3;
    HeadPoseOptions fixed = autoo;
    fixed.crop_refine_auto = false;
    fixed.crop_refine_passes = a.refinements;
    auto f = HeadPoseEstimator::Create(fixed, Landmarks68(), DefaultFaceModel());
    ASSERT_TRUE(f.ok());
    const FrameResult b = (*f)->Locate(crop);
    EXPECT_EQ(b.refinements, a.refinements);
    for (int k = 0; k < kNumLandmarks; ++k) {
      EXPECT_EQ(a.landmarks[k].x, b.landmarks[k].x) << file << " point " << k;
      EXPECT_EQ(a.landmarks[k].y, b.landmarks[k].y) << file << " point " << k;
    }
    // Threshold 0: every proposed box counts as off (all 3 passes); 1 (a whole box width):
    // none does.
    for (const auto& [shift, want] : {std::pair{0.0, 3}, std::pair{1.0, 0}}) {
      HeadPoseOptions o = autoo;
      o.crop_refine_min_shift = shift;
      auto e = HeadPoseEstimator::Create(o, Landmarks68(), DefaultFaceModel());
      ASSERT_TRUE(e.ok());
      const FrameResult c = (*e)->Locate(crop);
      EXPECT_EQ(c.refinements, want) << file << " min shift " << shift;
      EXPECT_EQ(c.landmark_fits, want + 1);
    }
  }
  EXPECT_GT(fewer, 0);  // auto saved passes on at least one of the centred crops
}

}  // namespace
}  // namespace heed::headpose
