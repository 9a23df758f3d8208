#include "heed/perception/lidar_camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "heed/perception/kitti_lidar.h"
#include "src/testing/test_util.h"

namespace heed::perception {
namespace {

TEST(EuclideanClusters, SeparatesBlobsAndDropsSmallOnes) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 10; ++i) pts.emplace_back(0.1 * i, 0, 0);     // a line, 0.1 m apart
  for (int i = 0; i < 6; ++i) pts.emplace_back(5 + 0.2 * i, 1, 0);  // another, 0.2 m apart
  pts.emplace_back(20, 20, 0);                                      // a lone point
  pts.emplace_back(20.3, 20, 0);
  const auto c = EuclideanClusters(pts, 0.25, 3);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].size(), 10u);
  EXPECT_EQ(c[1].size(), 6u);
  EXPECT_EQ(c[1].front(), 10);
  // A smaller tolerance splits the second line into singles, which are dropped.
  EXPECT_EQ(EuclideanClusters(pts, 0.15, 3).size(), 1u);
  EXPECT_TRUE(EuclideanClusters({}, 0.5, 1).empty());
}

// Points on the two visible faces of a 4 x 1.8 m box turned by `yaw`, centred at `c`.
std::vector<Eigen::Vector2d> LShapePoints(const Eigen::Vector2d& c, double yaw, double l, double w,
                                          const Eigen::Vector2d& sensor) {
  const Eigen::Vector2d e1(std::cos(yaw), std::sin(yaw)), e2(-std::sin(yaw), std::cos(yaw));
  std::vector<Eigen::Vector2d> pts;
  // The faces nearer the sensor.
  const double s1 = (sensor - c).dot(e1) < 0 ? -1 : 1, s2 = (sensor - c).dot(e2) < 0 ? -1 : 1;
  for (int i = 0; i <= 40; ++i) {
    const double u = -0.5 + i / 40.0;
    pts.push_back(c + e1 * (s1 * l / 2) + e2 * (u * w));
    pts.push_back(c + e1 * (u * l) + e2 * (s2 * w / 2));
  }
  return pts;
}

TEST(FitLShape, RecoversAnObliqueBoxFromTwoFaces) {
  const Eigen::Vector2d sensor(0, 0), c(12, 3);
  for (double yaw : {0.3, 1.0, -0.6}) {
    const auto pts = LShapePoints(c, yaw, 4.2, 1.7, sensor);
    const Rectangle r = FitLShape(pts, sensor, {4.2, 1.7});
    EXPECT_NEAR((r.centre - c).norm(), 0.0, 0.05) << yaw;
    const double d = std::remainder(r.heading_rad - yaw, std::numbers::pi / 2);
    EXPECT_NEAR(d, 0.0, 1.0 * std::numbers::pi / 180 + 1e-9) << yaw;
  }
}

TEST(FitLShape, GrowsTheHiddenLengthAwayFromTheSensor) {
  // Only the rear face of a car straight ahead is seen: full width, no length.
  std::vector<Eigen::Vector2d> rear;
  for (int i = 0; i <= 20; ++i) rear.emplace_back(10.0, -0.85 + 1.7 * i / 20.0);
  const Rectangle r = FitLShape(rear, {0, 0}, {4.2, 1.7});
  EXPECT_NEAR(r.centre.x(), 12.1, 1e-6);  // 10 m + half the length, behind the face
  EXPECT_NEAR(r.centre.y(), 0.0, 1e-6);
}

// A pinhole camera looking along the vehicle's x axis, lidar frame = vehicle frame.
CameraModel ForwardCamera() {
  CameraModel cam;
  cam.width = 1000;
  cam.height = 500;
  Eigen::Matrix4d cam_from_vehicle;
  cam_from_vehicle << 0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0, 0, 0, 0, 1;
  Eigen::Matrix<double, 3, 4> k;
  k << 500, 0, 500, 0, 0, 500, 250, 0, 0, 0, 1, 0;
  cam.image_from_lidar = k * cam_from_vehicle;
  cam.camera_from_lidar = cam_from_vehicle;
  return cam;
}

Box2D BoxAround(const CameraModel& cam, const std::vector<Eigen::Vector3d>& corners,
                ObjectClass cls) {
  Box2D b;
  b.x1 = b.y1 = 1e9;
  b.x2 = b.y2 = -1e9;
  for (const auto& p : corners) {
    const Eigen::Vector3d q = cam.image_from_lidar * p.homogeneous();
    b.x1 = std::min(b.x1, q.x() / q.z());
    b.x2 = std::max(b.x2, q.x() / q.z());
    b.y1 = std::min(b.y1, q.y() / q.z());
    b.y2 = std::max(b.y2, q.y() / q.z());
  }
  b.cls = cls;
  return b;
}

TEST(LocaliseBoxes, FindsAPedestrianInFrontOfAWall) {
  const CameraModel cam = ForwardCamera();
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 0.01);
  std::vector<Eigen::Vector3d> cloud;
  // Ground (z = -1.7), a wall at x = 20 m, a pedestrian (0.6 x 0.6 x 1.7 m column) at (10, 1).
  for (double x = 2; x < 25; x += 0.3)
    for (double y = -5; y < 5; y += 0.3) cloud.emplace_back(x, y, -1.7 + n(rng));
  for (double y = -5; y < 5; y += 0.05)
    for (double z = -1.6; z < 1.0; z += 0.05) cloud.emplace_back(20 + n(rng), y, z);
  for (double y = 0.7; y <= 1.3; y += 0.03)
    for (double z = -1.7; z < 0.0; z += 0.03) cloud.emplace_back(9.7 + n(rng), y, z);  // front face
  std::vector<Eigen::Vector3d> corners;
  for (double dx : {-0.3, 0.3})
    for (double dy : {-0.3, 0.3})
      for (double z : {-1.7, 0.0}) corners.emplace_back(10 + dx, 1 + dy, z);
  const Box2D box = BoxAround(cam, corners, ObjectClass::kPedestrian);
  LocaliserOptions o;
  o.ground_z_m = -1.7;
  o.pedestrian = {0.6, 0.6};
  auto r = LocaliseBoxes(cloud, Eigen::Matrix4d::Identity(), {cam}, {box}, o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_TRUE((*r)[0].ok) << (*r)[0].failure;
  EXPECT_NEAR((*r)[0].centre_m.x(), 10.0, 0.1);
  EXPECT_NEAR((*r)[0].centre_m.y(), 1.0, 0.1);
  EXPECT_EQ((*r)[0].cls, ObjectClass::kPedestrian);
  // A box over empty sky has no points.
  Box2D sky = box;
  sky.y1 = 0;
  sky.y2 = 10;
  auto s = LocaliseBoxes(cloud, Eigen::Matrix4d::Identity(), {cam}, {sky}, o);
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE((*s)[0].ok);
  EXPECT_FALSE((*s)[0].failure.empty());
}

// The shrunk box gate cuts the far end of an oblique car's side; the shape is fitted to the
// object grown over the whole box, so a car longer than the class size keeps its length.
TEST(LocaliseBoxes, GrowsTheObjectToTheWholeBox) {
  const CameraModel cam = ForwardCamera();
  const Eigen::Vector2d c(12, 4), sensor(0, 0);
  const double yaw = 0.5, l = 4.8, w = 1.8;
  std::vector<Eigen::Vector3d> cloud;
  for (double x = 2; x < 25; x += 0.3)
    for (double y = -5; y < 10; y += 0.3) cloud.emplace_back(x, y, -1.7);
  for (const Eigen::Vector2d& p : LShapePoints(c, yaw, l, w, sensor))
    for (double z = -1.4; z < -0.3; z += 0.1) cloud.emplace_back(p.x(), p.y(), z);
  const Eigen::Vector2d e1(std::cos(yaw), std::sin(yaw)), e2(-std::sin(yaw), std::cos(yaw));
  std::vector<Eigen::Vector3d> corners;
  for (double a : {-0.5, 0.5})
    for (double b : {-0.5, 0.5})
      for (double z : {-1.7, -0.3}) {
        const Eigen::Vector2d q = c + e1 * (a * l) + e2 * (b * w);
        corners.emplace_back(q.x(), q.y(), z);
      }
  const Box2D box = BoxAround(cam, corners, ObjectClass::kVehicle);
  LocaliserOptions o;
  o.ground_z_m = -1.7;
  o.box_shrink = 0.2;
  o.size_from_box = false;  // the lidar alone
  o.vehicle = {4.2, 1.7};   // shorter than this car
  auto grown = LocaliseBoxes(cloud, Eigen::Matrix4d::Identity(), {cam}, {box}, o);
  ASSERT_TRUE(grown.ok() && (*grown)[0].ok);
  EXPECT_NEAR(((*grown)[0].centre_m - c).norm(), 0.0, 0.08);
  o.grow_to_full_box = false;
  auto cut = LocaliseBoxes(cloud, Eigen::Matrix4d::Identity(), {cam}, {box}, o);
  ASSERT_TRUE(cut.ok() && (*cut)[0].ok);
  EXPECT_GT(((*cut)[0].centre_m - c).norm(), 0.2);  // completed to 4.2 m from a cut side
}

// Several cameras: a second camera looking 60 deg to the left sees a car the forward camera
// cannot; its box is localised through that camera's calibration.
TEST(LocaliseBoxes, SecondCameraLookingLeft) {
  const CameraModel front = ForwardCamera();
  CameraModel left = front;
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(-60.0 * std::numbers::pi / 180, Eigen::Vector3d::UnitZ()).matrix();
  Eigen::Matrix4d rot = Eigen::Matrix4d::Identity();
  rot.topLeftCorner<3, 3>() = r;  // vehicle -> a frame turned so that +x looks 60 deg left
  left.camera_from_lidar = front.camera_from_lidar * rot;
  left.image_from_lidar = front.image_from_lidar * rot;
  // A car-sized box (4 x 1.8 x 1.5 m) centred 12 m away at 60 deg left, its long side facing us.
  const Eigen::Vector2d c(12 * std::cos(std::numbers::pi / 3), 12 * std::sin(std::numbers::pi / 3));
  const Eigen::Vector2d e1(std::cos(std::numbers::pi / 3 + std::numbers::pi / 2),
                           std::sin(std::numbers::pi / 3 + std::numbers::pi / 2));
  const Eigen::Vector2d e2(std::cos(std::numbers::pi / 3), std::sin(std::numbers::pi / 3));
  std::vector<Eigen::Vector3d> cloud, corners;
  for (double u = -2.0; u <= 2.0; u += 0.05)
    for (double z = -1.6; z <= -0.2; z += 0.05) {
      const Eigen::Vector2d p = c + e1 * u - e2 * 0.9;  // the near long side
      cloud.emplace_back(p.x(), p.y(), z);
    }
  for (double a : {-2.0, 2.0})
    for (double b : {-0.9, 0.9})
      for (double z : {-1.7, -0.2}) {
        const Eigen::Vector2d p = c + e1 * a + e2 * b;
        corners.emplace_back(p.x(), p.y(), z);
      }
  Box2D box = BoxAround(left, corners, ObjectClass::kVehicle);
  box.camera = 1;
  LocaliserOptions o;
  o.ground_z_m = -1.7;
  o.vehicle = {4.0, 1.8};
  auto res = LocaliseBoxes(cloud, Eigen::Matrix4d::Identity(), {front, left}, {box}, o);
  ASSERT_TRUE(res.ok()) << res.status().message();
  ASSERT_TRUE((*res)[0].ok) << (*res)[0].failure;
  EXPECT_LT(((*res)[0].centre_m - c).norm(), 0.15);
  // The same box given to the forward camera finds nothing there.
  box.camera = 0;
  auto wrong = LocaliseBoxes(cloud, Eigen::Matrix4d::Identity(), {front, left}, {box}, o);
  ASSERT_TRUE(wrong.ok());
  EXPECT_FALSE((*wrong)[0].ok);
}

// A scan ray-cast by SynthesiseScan in a calibration where the lidar frame is the vehicle frame
// and camera 2 looks along x: pedestrians as boxes standing on the ground (z = -1.73).
struct PedestrianScene {
  io::KittiCalib calib;
  std::vector<KittiObject> objects;
  PedestrianScene() {
    calib.cam_from_velo << 0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0, 0, 0, 0, 1;
    calib.P2 << 721.5, 0, 609.6, 0, 0, 721.5, 172.9, 0, 0, 0, 1, 0;
  }
  // Centre (x ahead, y left) in the vehicle frame; l along x, w along y.
  void Add(double x, double y, double l, double w) {
    KittiObject o;
    o.type = "Pedestrian";
    o.X = -y;
    o.Y = 1.73;  // bottom on the ground, rectified camera frame (y down)
    o.Z = x;
    o.l = l;
    o.w = w;
    o.h = 1.75;
    o.ry = -std::numbers::pi / 2;  // the box's length along the vehicle's x
    objects.push_back(o);
  }
  // The 2D box of object i: its 3D box projected, widened by `pad` of its width on each side
  // (a detector's box around arms and legs).
  Box2D BoxOf(size_t i, double pad) const {
    const KittiObject& o = objects[i];
    std::vector<Eigen::Vector3d> corners;
    for (double a : {-0.5, 0.5})
      for (double b : {-0.5, 0.5})
        for (double z : {-1.73, -1.73 + o.h})
          corners.emplace_back(o.Z + a * o.l, -o.X + b * o.w, z);
    Box2D box = BoxAround(calib.Camera2(), corners, ObjectClass::kPedestrian);
    const double grow = pad * (box.x2 - box.x1);
    box.x1 -= grow;
    box.x2 += grow;
    return box;
  }
  Result<std::vector<LocalisedObject>> Localise(const std::vector<Box2D>& boxes, bool resolve,
                                                bool ground_cue = true) const {
    ScanOptions scan;
    scan.range_noise_sd_m = 0.01;
    const auto cloud = SynthesiseScan(objects, calib, 1.73, scan, 7);
    LocaliserOptions o;
    o.ground_z_m = -1.73;
    o.resolve_overlaps = resolve;
    o.ground_contact_cue = ground_cue;
    return LocaliseBoxes(cloud, calib.VehicleFromVelo(), {calib.Camera2()}, boxes, o);
  }
  double Error(const std::vector<LocalisedObject>& r, size_t i) const {
    return (r[i].centre_m - Eigen::Vector2d(objects[i].Z, -objects[i].X)).norm();
  }
};

// A far pedestrian mostly hidden behind a near one: the far box holds more of the near one than
// of its own; it takes its own (farther) cluster, and the near one keeps its. (Without the
// ground-contact cue, as for a box whose bottom edge is hidden or off the ground.)
TEST(LocaliseBoxes, ABoxThatSeesTheObjectInFrontTakesItsOwn) {
  PedestrianScene s;
  s.Add(8.0, 0.5, 0.6, 0.6);    // near
  s.Add(16.0, 0.55, 0.6, 0.6);  // far, a quarter of it visible right of the near one
  const std::vector<Box2D> boxes = {s.BoxOf(0, 0.2), s.BoxOf(1, 0.2)};
  ASSERT_GT(boxes[1].x2, boxes[0].x2);  // the far box sticks out on the right
  ASSERT_LT(boxes[1].x1, boxes[0].x2);  // and overlaps the near one
  auto on = s.Localise(boxes, true, false);
  ASSERT_TRUE(on.ok()) << on.status().message();
  ASSERT_TRUE((*on)[0].ok && (*on)[1].ok);
  EXPECT_LT(s.Error(*on, 0), 0.3);
  EXPECT_LT(s.Error(*on, 1), 0.3);
  auto off = s.Localise(boxes, false, false);
  ASSERT_TRUE(off.ok() && (*off)[1].ok);
  EXPECT_GT(s.Error(*off, 1), 5.0);  // without: the far box reports the near pedestrian
  EXPECT_LT(s.Error(*off, 0), 0.3);
}

// A far pedestrian wholly behind a near one has no points of its own: it is reported hidden, not
// at the near one's place. The same box given twice is one object: both keep it.
TEST(LocaliseBoxes, AWhollyHiddenObjectIsNotLocalisedAtItsOccluder) {
  PedestrianScene s;
  s.Add(8.0, 0.5, 0.6, 0.6);
  s.Add(20.0, 1.25, 0.6, 0.6);  // straight behind, its box inside the near one's
  Box2D far = s.BoxOf(1, 0.0);
  const Box2D near = s.BoxOf(0, 0.0);
  ASSERT_GT(far.x1, near.x1);
  ASSERT_LT(far.x2, near.x2);
  auto r = s.Localise({near, far}, true);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_TRUE((*r)[0].ok);
  EXPECT_LT(s.Error(*r, 0), 0.3);
  EXPECT_FALSE((*r)[1].ok);
  EXPECT_NE((*r)[1].failure.find("hidden"), std::string::npos) << (*r)[1].failure;
  auto off = s.Localise({near, far}, false);
  ASSERT_TRUE(off.ok() && (*off)[1].ok);
  EXPECT_GT(s.Error(*off, 1), 10.0);  // without: the near pedestrian's place
  auto twice = s.Localise({near, near}, true);
  ASSERT_TRUE(twice.ok() && (*twice)[0].ok && (*twice)[1].ok);
  EXPECT_LT(s.Error(*twice, 0), 0.3);
  EXPECT_NEAR(((*twice)[0].centre_m - (*twice)[1].centre_m).norm(), 0.0, 1e-9);
}

TEST(LocaliseBoxes, badarg) {
  const CameraModel cam = ForwardCamera();
  Box2D b;
  b.x1 = 10;
  b.x2 = 5;  // inverted
  b.y2 = 10;
  EXPECT_FALSE(LocaliseBoxes({}, Eigen::Matrix4d::Identity(), {cam}, {b}, {}).ok());
  b.x2 = 20;
  b.camera = 3;  // no such camera
  auto r = LocaliseBoxes({}, Eigen::Matrix4d::Identity(), {cam}, {b}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("camera index 3"), std::string::npos);
  b.camera = 0;
  b.y1 = std::nan("");
  EXPECT_FALSE(LocaliseBoxes({}, Eigen::Matrix4d::Identity(), {cam}, {b}, {}).ok());
  LocaliserOptions o;
  o.cluster_tolerance_m = 0;
  EXPECT_FALSE(LocaliseBoxes({}, Eigen::Matrix4d::Identity(), {cam}, {}, o).ok());
}

TEST(KittiCalib, badarg) {
  testing::ScratchDir dir;
  EXPECT_FALSE(ReadKittiCalib(dir.Sub("none.txt")).ok());
  auto r = ReadKittiCalib(dir.Write("c.txt", "P2: 1 2 3\nR0_rect: 1 0 0 0 1 0 0 0 1\n"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("c.txt:1"), std::string::npos) << r.status().message();
  auto l = ReadKittiLabels(dir.Write("l.txt", "0 1 Car 0 0 0 1 2 3\n"));
  ASSERT_FALSE(l.ok());
  EXPECT_NE(l.status().message().find("l.txt:1"), std::string::npos);
}

// Golden check on real KITTI geometry (required: fails when ../shared/data is absent).
TEST(KittiLocalisation, GoldenOnTwoSequences) {
  const std::string root = std::string(HEED_SOURCE_DIR) + "/../shared/data/kitti_tracking";
  ASSERT_TRUE(std::filesystem::is_directory(root)) << "../shared/data/kitti_tracking is missing";
  LocalisationEvalOptions o;
  o.frame_step = 20;
  auto r = EvalKittiLocalisation(root, {"0002", "0013"}, o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_GT(r->overall.objects, 40u);
  EXPECT_EQ(r->overall.localised, r->overall.objects);
  EXPECT_GE(r->overall.fraction_within, 0.96);  // 97.0 % when written (64 of 66)
  EXPECT_LT(r->overall.median_error_m, 0.15);
  // The L-shape completion beats the plain mean of the visible points by far.
  EXPECT_LT(r->overall.median_error_m, 0.5 * r->overall.mean_points_error_m);
  // One record per scored object, agreeing with the score.
  ASSERT_EQ(r->records.size(), r->overall.objects);
  size_t within = 0;
  for (const LocalisedRecord& x : r->records) {
    EXPECT_TRUE(x.sequence == "0002" || x.sequence == "0013") << x.sequence;
    EXPECT_LE(x.range_m, o.max_range_m);
    EXPECT_NEAR(x.error_m, std::hypot(x.error_x_m, x.error_y_m), 1e-9);
    within += x.localised && x.error_m <= o.pass_m ? 1 : 0;
  }
  EXPECT_EQ(within, r->overall.within);
}

}  // namespace
}  // namespace heed::perception
