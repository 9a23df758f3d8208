#include "heed/ingest/topic_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "heed/ingest/geo.h"

namespace heed::ingest {
namespace {

TEST(TopicMap, ParsesEveryRole) {
  auto m = ParseTopicMap(R"(
head: {pose: /dms/head_pose}
ego: {pose: /odom}
objects:
  topic: /tracks
  array: objects
  fields: {id: id, class: label, x: pose.position.x, y: pose.position.y, width: dimensions.y,
           length: dimensions.x}
  class_map: {0: vehicle, 1: pedestrian, 2: bike}
  frame: map
  tracked: false
defaults: {driver: B, eye_point_m: [0.5, 0.3], laps: [{lap: 2, start: 10, end: 20},
                                                      {lap: 1, start: 0, end: 10}]}
)",
                         "t.yaml");
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->head.pose, "/dms/head_pose");
  EXPECT_EQ(m->ego.pose, "/odom");
  EXPECT_EQ(m->objects.array, "objects");
  EXPECT_EQ(m->objects.fields.length, "dimensions.x");
  EXPECT_EQ(m->objects.class_map.at("2"), "bike");
  EXPECT_EQ(m->objects.frame, ObjectsRole::Frame::kMap);
  EXPECT_FALSE(m->objects.tracked);
  EXPECT_EQ(*m->defaults.driver, "B");
  EXPECT_FALSE(m->defaults.drive.has_value());
  EXPECT_DOUBLE_EQ(m->defaults.eye_point_m->y, 0.3);
  ASSERT_EQ(m->defaults.laps->size(), 2u);
  EXPECT_EQ((*m->defaults.laps)[0].lap, 1);  // sorted by start
}

TEST(TopicMap, TfAndFixForms) {
  auto tf = ParseTopicMap("ego: {pose: /tf, parent: map, child: base_link}\n", "t.yaml");
  ASSERT_TRUE(tf.ok()) << tf.status().message();
  EXPECT_EQ(tf->ego.child, "base_link");
  auto fix = ParseTopicMap("ego: {fix: /fix, imu: /imu/data}\n", "t.yaml");
  ASSERT_TRUE(fix.ok()) << fix.status().message();
  EXPECT_EQ(fix->ego.imu, "/imu/data");
  auto img = ParseTopicMap("head: {images: /cam, headpose: {detector: blazeface}}\n", "t.yaml");
  ASSERT_TRUE(img.ok()) << img.status().message();
  EXPECT_EQ(img->head.headpose.at("detector"), "blazeface");
}

TEST(TopicMap, BoxesCloudForm) {
  auto m = ParseTopicMap(R"(
objects:
  boxes: /detections
  array: detections
  fields: {class: label, score: score, x_center: cx, y_center: cy, width: w, height: h}
  cloud: /velodyne_points
  camera_info: /cam/camera_info
  lidar_to_camera: {parent: cam, child: velo}
  lidar_to_vehicle: [1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 1.7, 0, 0, 0, 1]
  max_cloud_offset_s: 0.03
  ground_z_m: -1.7
  min_score: 0.4
)",
                         "t.yaml");
  ASSERT_TRUE(m.ok()) << m.status().message();
  const BoxCloudRole& b = m->objects.box_cloud;
  EXPECT_TRUE(m->objects.named());
  EXPECT_FALSE(m->objects.tracked);
  EXPECT_EQ(b.cloud, "/velodyne_points");
  EXPECT_TRUE(b.fields.centre_form());
  EXPECT_EQ(b.fields.height, "h");
  EXPECT_TRUE(b.lidar_to_camera.from_tf);
  EXPECT_EQ(b.lidar_to_camera.parent, "cam");
  EXPECT_FALSE(b.lidar_to_vehicle.from_tf);
  EXPECT_EQ(b.lidar_to_vehicle.matrix[11], 1.7);
  EXPECT_EQ(b.vehicle_frame, "base_link");
  EXPECT_DOUBLE_EQ(b.max_cloud_offset_s, 0.03);
  EXPECT_DOUBLE_EQ(b.min_score, 0.4);
}

void ExpectError(const std::string& yaml, const std::string& part) {
  auto m = ParseTopicMap(yaml, "map.yaml");
  ASSERT_FALSE(m.ok()) << yaml;
  EXPECT_EQ(m.status().code(), ErrorCode::kInvalidInput);
  EXPECT_NE(m.status().message().find("map.yaml"), std::string::npos) << m.status().message();
  EXPECT_NE(m.status().message().find(part), std::string::npos) << m.status().message();
  EXPECT_EQ(m.status().message().find('\n'), std::string::npos);
}

TEST(TopicMap, Badarg) {
  ExpectError("head: {poze: /x}\n", "key 'head.poze': unknown key");
  ExpectError("head: {pose: /x, images: /y}\n", "either 'pose' or 'images'");
  ExpectError("ego: {pose: /tf, parent: map}\n", "key 'ego.child'");
  ExpectError("ego: {fix: /fix}\n", "key 'ego.imu'");
  ExpectError("objects: {topic: /o, fields: {class: c, x: a}}\n", "key 'objects.fields.y': missing");
  ExpectError("objects: {topic: /o, fields: {class: c, x: a, y: b}, frame: world}\n",
              "key 'objects.frame'");
  ExpectError("objects: {topic: /o, fields: {class: c, x: a, y: b}, tracked: maybe}\n",
              "key 'objects.tracked'");
  ExpectError("objects: {topic: /o, fields: {class: c, x: a, y: b}, class_map: {0: tree}}\n",
              "key 'objects.class_map.0'");
  const std::string box = "objects: {boxes: /b, cloud: /c, camera_info: /i, ";
  ExpectError(box + "fields: {class: l, x_min: a, y_min: b, x_max: c}}\n",
              "key 'objects.fields.y_max': missing");
  ExpectError(box + "fields: {class: l, x_min: a, y_min: b, x_max: c, y_max: d, width: w}}\n",
              "x_min, y_min, x_max, y_max or as x_center");
  ExpectError("objects: {boxes: /b, camera_info: /i, fields: {class: l}}\n",
              "key 'objects.cloud': missing");
  ExpectError("objects: {boxes: /b, cloud: /c, fields: {class: l}}\n",
              "key 'objects.camera_info': missing");
  ExpectError(box + "lidar_to_camera: [1, 2], fields: {class: l}}\n",
              "key 'objects.lidar_to_camera': a matrix must be 16 numbers");
  ExpectError(box + "tracked: true, fields: {class: l, x_min: a, y_min: b, x_max: c, y_max: d}}\n",
              "key 'objects.tracked': boxes are detections");
  ExpectError("objects: {topic: /o, cloud: /c, fields: {class: c, x: a, y: b}}\n",
              "key 'objects.cloud': only with 'boxes'");
  ExpectError("defaults: {eye_point_m: [1]}\n", "key 'defaults.eye_point_m'");
  ExpectError("defaults: {laps: [{lap: 1, start: 5, end: 2}]}\n", "key 'defaults.laps[0]'");
  ExpectError("[1, 2]\n", "top level must be a mapping");
  ExpectError("head: {pose: [\n", "malformed YAML");
  ExpectError("defaults: {driver: A}\n", "names no role");
}

TEST(TopicMap, MissingFileIsIoError) {
  auto m = ReadTopicMap("/nonexistent/topics.yaml");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), ErrorCode::kIo);
}

TEST(Geo, EcefOfKnownPoints) {
  const Ecef e = GeodeticToEcef(0, 0, 0);
  EXPECT_NEAR(e.x, 6378137.0, 1e-6);
  EXPECT_NEAR(e.y, 0.0, 1e-6);
  const Ecef pole = GeodeticToEcef(90, 0, 0);
  EXPECT_NEAR(pole.z, 6356752.314245, 1e-5);  // WGS84 semi-minor axis
  const Ecef up = GeodeticToEcef(0, 90, 100);
  EXPECT_NEAR(up.y, 6378237.0, 1e-6);
}

TEST(Geo, EastNorthMatchesTheLengthOfADegree) {
  // At 45 deg latitude one degree of latitude is 111132.95 m and one of longitude 78846.81 m
  // (WGS84); over 0.001 deg the plane and the ellipsoid agree to millimetres.
  const LocalTangentPlane p(45.0, 7.0, 0.0);
  const Vec2 n = p.EastNorth(45.001, 7.0, 0.0);
  EXPECT_NEAR(n.x, 0.0, 1e-6);
  EXPECT_NEAR(n.y, 111.13295, 0.005);
  const Vec2 e = p.EastNorth(45.0, 7.001, 0.0);
  EXPECT_NEAR(e.x, 78.84681, 0.005);
  EXPECT_NEAR(e.y, 0.0, 0.001);  // the plane's curvature drop is in "up", north stays ~0
  const Vec2 o = p.EastNorth(45.0, 7.0, 0.0);
  EXPECT_NEAR(std::hypot(o.x, o.y), 0.0, 1e-9);
  // Altitude does not move the point in the plane (only up).
  const Vec2 h = p.EastNorth(45.0, 7.0, 500.0);
  EXPECT_NEAR(std::hypot(h.x, h.y), 0.0, 1e-6);
}

}  // namespace
}  // namespace heed::ingest
