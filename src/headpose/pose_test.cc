#include "heed/headpose/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "heed/headpose/sequence.h"
#include "src/testing/test_util.h"

namespace heed::headpose {
namespace {

// Projects model points with a known pose through a pinhole camera.
Landmarks Project(const FaceModel& m, const HeadAngles& a, const Eigen::Vector3d& t,
                  const CameraIntrinsics& k, bool planar_template = false) {
  Landmarks l{};
  const Eigen::Matrix3d r = CameraFromHead(a);
  for (int i = 0; i < kNumLandmarks; ++i) {
    Eigen::Vector3d p = m.points[i];
    if (planar_template) {
      p = Eigen::Vector3d::Zero();
      for (int j = 0; j < 4; ++j) {
        if (kIppeLandmarks[j] == i) p = {m.ippe_template[j].x(), m.ippe_template[j].y(), 0.0};
      }
      // Other landmarks: spread them out so the eye-corner check sees a face.
    }
    const Eigen::Vector3d c = r * p + t;
    l[i] = {k.fx * c.x() / c.z() + k.cx, k.fy * c.y() / c.z() + k.cy};
  }
  return l;
}

TEST(HeadAngles, RoundTrip) {
  for (const HeadAngles a : {HeadAngles{30, -10, 5}, HeadAngles{-60, 20, -15}, HeadAngles{0, 0, 0},
                             HeadAngles{85, 5, 40}}) {
    const HeadAngles b = AnglesFromCameraFromHead(CameraFromHead(a));
    EXPECT_NEAR(a.yaw_deg, b.yaw_deg, 1e-9);
    EXPECT_NEAR(a.pitch_deg, b.pitch_deg, 1e-9);
    EXPECT_NEAR(a.roll_deg, b.roll_deg, 1e-9);
  }
  // Positive yaw (the subject turns to their own right) moves the nose to the image's left:
  // the head's forward axis (-z) gets a negative image x.
  const Eigen::Vector3d nose = CameraFromHead({30, 0, 0}) * Eigen::Vector3d(0, 0, -1);
  EXPECT_LT(nose.x(), 0);
  // Positive pitch tilts the head up: the nose moves up the image (negative y).
  EXPECT_LT((CameraFromHead({0, 20, 0}) * Eigen::Vector3d(0, 0, -1)).y(), 0);
}

TEST(SolvePose, FullSolverRecoversAKnownPose) {
  const FaceModel& m = DefaultFaceModel();
  const CameraIntrinsics k = CameraIntrinsics::Default(640, 480, 1.2);
  for (const HeadAngles a : {HeadAngles{25, -10, 5}, HeadAngles{-40, 15, -8}, HeadAngles{0, 0, 0},
                             HeadAngles{10, 25, 20}}) {
    const Landmarks l = Project(m, a, {0.03, -0.02, 0.6}, k);
    auto pose = SolvePose(l, k, m, PoseSolver::kFull);
    ASSERT_TRUE(pose.ok()) << pose.status().message();
    EXPECT_NEAR(pose->angles.yaw_deg, a.yaw_deg, 0.5);
    EXPECT_NEAR(pose->angles.pitch_deg, a.pitch_deg, 0.5);
    EXPECT_NEAR(pose->angles.roll_deg, a.roll_deg, 0.5);
    EXPECT_NEAR(pose->head_in_camera_m.z(), 0.6, 1e-3);
    EXPECT_LT(pose->rms_reprojection_px, 1e-3);
  }
}

TEST(SolvePose, IppeRecoversAKnownPoseOfThePlanarTemplate) {
  const FaceModel& m = DefaultFaceModel();
  const CameraIntrinsics k = CameraIntrinsics::Default(640, 480, 1.0);
  for (const HeadAngles a :
       {HeadAngles{20, -5, 3}, HeadAngles{-30, 10, -10}, HeadAngles{5, 0, 0}}) {
    Landmarks l = Project(m, a, {0.0, 0.0, 0.5}, k, /*planar_template=*/true);
    auto pose = SolvePose(l, k, m, PoseSolver::kIppe4);
    ASSERT_TRUE(pose.ok()) << pose.status().message();
    EXPECT_NEAR(pose->angles.yaw_deg, a.yaw_deg, 0.5);
    EXPECT_NEAR(pose->angles.pitch_deg, a.pitch_deg, 0.5);
    EXPECT_NEAR(pose->angles.roll_deg, a.roll_deg, 0.5);
  }
}

TEST(SolvePose, badarg) {
  const FaceModel& m = DefaultFaceModel();
  const CameraIntrinsics k = CameraIntrinsics::Default(640, 480, 1.0);
  Landmarks same{};  // every landmark at (0, 0)
  EXPECT_FALSE(SolvePose(same, k, m, PoseSolver::kFull).ok());
  Landmarks nan = Project(m, {}, {0, 0, 0.5}, k);
  nan[10].x = std::nan("");
  const auto r = SolvePose(nan, k, m, PoseSolver::kIppe4);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("not finite"), std::string::npos);
  EXPECT_FALSE(ParsePoseSolver("epnp").ok());
}

TEST(FitFaceModel, RecoversAFaceFromExactProjections) {
  // Weak-perspective projections of a known face under known rotations.
  const FaceModel truth = DefaultFaceModel();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> yaw(-50, 50), pitch(-20, 20), roll(-15, 15);
  std::vector<LabelledLandmarks> samples;
  for (int i = 0; i < 40; ++i) {
    LabelledLandmarks s;
    s.label = {yaw(rng), pitch(rng), roll(rng)};
    s.image_width = s.image_height = 400;
    s.focal_factor = 20.0;  // nearly orthographic, like the fit's model
    const CameraIntrinsics k = CameraIntrinsics::Default(400, 400, 20.0);
    s.landmarks = Project(truth, s.label, {0, 0, 8000.0 / 400 * 0.6}, k);
    samples.push_back(s);
  }
  auto fit = FitFaceModel(samples, {}, truth);
  ASSERT_TRUE(fit.ok()) << fit.status().message();
  EXPECT_EQ(fit->samples_used, 40);
  EXPECT_LT(fit->mean_residual, 0.01);
  EXPECT_NEAR(fit->depth_scale, 1.0, 0.15);
  // Centre the truth like the fit does, then compare point by point (metres).
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : truth.points) c += p;
  c /= kNumLandmarks;
  double worst = 0;
  for (int j = 0; j < kNumLandmarks; ++j) {
    worst = std::max(worst, (fit->model.points[j] - (truth.points[j] - c)).norm());
  }
  EXPECT_LT(worst, 0.006);
}

TEST(FitFaceModel, badarg) {
  EXPECT_FALSE(FitFaceModel({}, {}, DefaultFaceModel()).ok());
  FaceFitOptions o;
  o.iterations = 0;
  EXPECT_FALSE(FitFaceModel({}, o, DefaultFaceModel()).ok());
}

TEST(FaceModel, SavesAndLoads) {
  testing::ScratchDir dir;
  const std::string path = dir.Sub("model.json");
  ASSERT_TRUE(SaveFaceModel(DefaultFaceModel(), path).ok());
  auto m = LoadFaceModel(path);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_NEAR(m->points[30].z(), DefaultFaceModel().points[30].z(), 1e-6);
  EXPECT_EQ(m->blazeface_keypoint_mapping.valid,
            DefaultFaceModel().blazeface_keypoint_mapping.valid);
  const std::string bad = dir.Write("bad.json", R"({"points_m": [[0, 0, 0]]})");
  auto b = LoadFaceModel(bad);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("points_m"), std::string::npos);
  EXPECT_FALSE(LoadFaceModel(dir.Write("trunc.json", "{\"points_m\": [")).ok());
}

TEST(DefaultFaceModel, IsAPlausibleFace) {
  const FaceModel& m = DefaultFaceModel();
  EXPECT_NEAR((m.points[45] - m.points[36]).norm(), 0.09, 1e-6);
  EXPECT_LT(m.points[30].z(), m.points[36].z());  // the nose tip is nearer the camera
  EXPECT_GT(m.points[8].y(), m.points[30].y());   // the chin is below the nose
  EXPECT_GT(m.points[45].x(), m.points[36].x());  // the subject's left eye is on the image right
  EXPECT_TRUE(m.blazeface_keypoint_mapping.valid);
  EXPECT_TRUE(m.crop_refine_mapping.valid);
}

TEST(VehicleFrame, CameraFacingTheDriver) {
  VehicleFrameOptions o;
  // Facing the camera (straight ahead) is yaw 0.
  VehicleAngles a = ToVehicleFrame(CameraFromHead({0, 0, 0}), o);
  EXPECT_NEAR(a.yaw_deg, 0, 1e-9);
  EXPECT_NEAR(a.pitch_deg, 0, 1e-9);
  // Turning to one's own right (label yaw +30) is vehicle yaw -30 (left positive).
  a = ToVehicleFrame(CameraFromHead({30, 0, 0}), o);
  EXPECT_NEAR(a.yaw_deg, -30, 1e-9);
  // Head up is pitch up; a right-ear-down tilt is positive roll.
  a = ToVehicleFrame(CameraFromHead({0, 15, 0}), o);
  EXPECT_NEAR(a.pitch_deg, 15, 1e-9);
  // Camera mounted 20 deg to the left and 10 deg up: facing it is yaw 20, pitch 10.
  o.camera_yaw_deg = 20;
  o.camera_pitch_deg = 10;
  a = ToVehicleFrame(CameraFromHead({0, 0, 0}), o);
  EXPECT_NEAR(a.yaw_deg, 20, 1e-9);
  EXPECT_NEAR(a.pitch_deg, 10, 1e-9);
}

TEST(VehicleFrame, NeutralYawFromStraightDriving) {
  std::vector<EgoPose> ego;
  for (int i = 0; i <= 200; ++i) {
    EgoPose p;
    p.t = i * 0.1;
    // Straight at 10 m/s for 10 s, then a turn at 20 deg/s.
    const double turn = i > 100 ? (i - 100) * 0.1 * 20.0 * std::numbers::pi / 180 : 0.0;
    p.heading_rad = turn;
    p.x_m = i * 1.0;
    p.speed_mps = 10.0;
    ego.push_back(p);
  }
  std::vector<double> t, yaw;
  for (int i = 0; i < 600; ++i) {
    t.push_back(i / 30.0);
    yaw.push_back(i / 30.0 < 10.0 ? 4.0 + (i % 3 - 1) : 40.0);  // 4 deg offset while straight
  }
  VehicleFrameOptions o;
  auto n = CalibrateNeutralYaw(t, yaw, ego, o);
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_NEAR(*n, 4.0, 1e-9);
  // Too slow: no straight frames above the threshold.
  o.straight_min_speed_mps = 20;
  EXPECT_FALSE(CalibrateNeutralYaw(t, yaw, ego, o).ok());
}

}  // namespace
}  // namespace heed::headpose
