#include "heed/ingest/live_roles.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "heed/ingest/drive_recording.h"
#include "heed/ingest/to_drive.h"
#include "heed/recording/ros_encoder.h"

namespace heed::ingest {
namespace {

using namespace heed::recording;  // NOLINT(google-build-using-namespace): messages built with the codec
namespace fs = std::filesystem;

// NaN-aware equality of doubles (a missing orientation is NaN on both sides).
bool Same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

Drive SyntheticDrive() {
  Drive d;
  const double t0 = 1600000000.0;
  for (int i = 0; i < 90; ++i) {
    HeadSample h;
    h.t = t0 + i / 30.0;
    h.yaw_deg = 40.0 * std::sin(i * 0.1);
    h.pitch_deg = -10.0 + i * 0.2;
    h.roll_deg = 2.0;
    h.confidence = i == 17 ? 0.2 : 0.9;  // written without an orientation (NaN)
    d.head.push_back(h);
  }
  for (int i = 0; i < 30; ++i) {
    const double t = t0 + 0.1 * i;
    d.ego.push_back({t, 1.5 * i, -0.5 * i, 0.01 * i, 12.0});
    Detection car;
    car.t = t;
    car.cls = ObjectClass::kVehicle;
    car.x_m = 10.0 - 0.2 * i;
    car.y_m = 2.0;
    car.id = 3;
    car.width_m = 1.8;
    car.length_m = 4.2;
    d.objects.push_back(car);
    Detection ped = car;
    ped.cls = ObjectClass::kPedestrian;
    ped.id = 8;
    ped.x_m = 6.0;
    ped.y_m = -1.0 + 0.05 * i;
    ped.width_m = 0.5;
    ped.length_m = 0.5;
    d.objects.push_back(ped);
  }
  return d;
}

// Every message of a simulated bag fed one by one to LiveRoles gives exactly the head samples,
// ego poses and objects that the batch conversion (heed ingest / analyze / replay) reads.
TEST(LiveRolesTest, SameInputsAsTheBatchConversion) {
  const fs::path dir = fs::temp_directory_path() / ("heed_live_roles_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string bag = (dir / "drive.bag").string();
  ASSERT_TRUE(WriteDriveRecording(SyntheticDrive(), bag).ok());
  auto map = ParseTopicMap(DriveRecordingTopicMap(), "topics.yaml");
  ASSERT_TRUE(map.ok()) << map.status().message();
  auto batch = ReadRecordingDrive(bag, *map);
  ASSERT_TRUE(batch.ok()) << batch.status().message();
  auto live = LiveRoles::Create(*map);
  ASSERT_TRUE(live.ok()) << live.status().message();
  ASSERT_EQ(live->topics().size(), 3u);
  auto rec = OpenRecording(bag);
  ASSERT_TRUE(rec.ok());
  std::vector<HeadSample> head;
  std::vector<EgoPose> ego;
  std::vector<Detection> objects;
  LiveInput in;
  auto read = (*rec)->Read({}, [&](const RawMessage& m) -> Status {
    const TopicInfo& info = (*rec)->topics()[m.topic];
    size_t index = 99;
    for (size_t i = 0; i < live->topics().size(); ++i) {
      if (live->topics()[i].topic == info.name) index = i;
    }
    if (index == 99) return InvalidInput("unexpected topic " + info.name);
    HEED_RETURN_IF_ERROR(live->Decode(index, info.type, info.definition, m.data, -1.0, &in));
    switch (in.type) {
      case LiveInput::Type::kHead:
        head.push_back(in.head);
        break;
      case LiveInput::Type::kEgo:
        ego.push_back(in.ego);
        break;
      case LiveInput::Type::kStep:
        objects.insert(objects.end(), in.step.begin(), in.step.end());
        break;
      case LiveInput::Type::kNone:
        break;
    }
    return Status::Ok();
  });
  ASSERT_TRUE(read.ok()) << read.status().message();
  const Drive& want = batch->drive;
  ASSERT_EQ(head.size(), want.head.size());
  size_t nan_samples = 0;
  for (size_t i = 0; i < head.size(); ++i) {
    EXPECT_EQ(head[i].t, want.head[i].t) << i;
    EXPECT_TRUE(Same(head[i].yaw_deg, want.head[i].yaw_deg)) << i;
    EXPECT_TRUE(Same(head[i].pitch_deg, want.head[i].pitch_deg)) << i;
    EXPECT_TRUE(Same(head[i].roll_deg, want.head[i].roll_deg)) << i;
    nan_samples += std::isnan(head[i].yaw_deg) ? 1 : 0;
  }
  EXPECT_EQ(nan_samples, 1u);
  ASSERT_EQ(ego.size(), want.ego.size());
  for (size_t i = 0; i < ego.size(); ++i) {
    EXPECT_EQ(ego[i].t, want.ego[i].t);
    EXPECT_EQ(ego[i].x_m, want.ego[i].x_m);
    EXPECT_EQ(ego[i].heading_rad, want.ego[i].heading_rad);
    EXPECT_TRUE(Same(ego[i].speed_mps, want.ego[i].speed_mps));
  }
  ASSERT_EQ(objects.size(), want.objects.size());
  ASSERT_EQ(objects.size(), 60u);
  for (size_t i = 0; i < objects.size(); ++i) {
    EXPECT_EQ(objects[i].t, want.objects[i].t);
    EXPECT_EQ(objects[i].cls, want.objects[i].cls);
    EXPECT_EQ(objects[i].id, want.objects[i].id);
    EXPECT_EQ(objects[i].x_m, want.objects[i].x_m);
    EXPECT_EQ(objects[i].y_m, want.objects[i].y_m);
    EXPECT_TRUE(Same(objects[i].width_m, want.objects[i].width_m));
  }
  fs::remove_all(dir);
}

TEST(LiveRolesTest, RolesNotFollowedLive_badarg) {
  for (const char* yaml : {
           "head: {images: /cam}\n",
           "head: {pose: /h}\nego: {pose: /tf, parent: map, child: base_link}\n",
           "head: {pose: /h}\nego: {fix: /fix, imu: /imu}\n",
           "head: {pose: /h}\nobjects: {topic: /o, array: a, fields: {class: c, x: x, y: y},"
           " tracked: false}\n",
           "ego: {pose: /odom}\n",
       }) {
    auto map = ParseTopicMap(yaml, "t.yaml");
    ASSERT_TRUE(map.ok()) << yaml << map.status().message();
    auto r = LiveRoles::Create(*map);
    ASSERT_FALSE(r.ok()) << yaml;
    EXPECT_NE(r.status().message().find("t.yaml: key '"), std::string::npos)
        << r.status().message();
  }
}

// A publisher of the wrong type, a definition that does not parse and bytes cut short: one
// error naming the topic and the type; the reader recovers when a good publisher follows.
TEST(LiveRolesTest, WrongTypeBadDefinitionAndShortBytes_badarg) {
  auto map = ParseTopicMap("head: {pose: /head}\n", "t.yaml");
  ASSERT_TRUE(map.ok());
  auto live = LiveRoles::Create(*map);
  ASSERT_TRUE(live.ok());
  recording::internal::Encoder e(false);
  e.Header(1600000000.5, 0, "base_link");
  e.Pose(0, 0, 0, 0, 0, 1);
  LiveInput in;
  Status st = live->Decode(0, "std_msgs/String", "string data\n", e.bytes(), 0, &in);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("topic /head"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("std_msgs/String cannot play this role"), std::string::npos)
      << st.message();
  st = live->Decode(0, "geometry_msgs/PoseStamped", "Header header\nno_such/Type pose\n",
                    e.bytes(), 0, &in);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("message definition"), std::string::npos) << st.message();
  const std::string def = recording::internal::PoseStampedDef(false);
  const auto bytes = e.bytes();
  st = live->Decode(0, "geometry_msgs/PoseStamped", def, bytes.first(bytes.size() - 20), 0, &in);
  ASSERT_FALSE(st.ok());
  st = live->Decode(0, "geometry_msgs/PoseStamped", def, bytes, 0, &in);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(in.type, LiveInput::Type::kHead);
  EXPECT_EQ(in.t, 1600000000.5);
  EXPECT_NEAR(in.head.yaw_deg, 0.0, 1e-12);
}

// Objects in the map frame are placed with the latest ego pose received before them.
TEST(LiveRolesTest, MapFrameObjectsUseTheLatestEgoPose) {
  auto map = ParseTopicMap(
      "head: {pose: /head}\nego: {pose: /odom}\nobjects: {topic: /o, array: objects, fields: "
      "{id: id, class: label, x: x, y: y}, frame: map}\n",
      "t.yaml");
  ASSERT_TRUE(map.ok()) << map.status().message();
  auto live = LiveRoles::Create(*map);
  ASSERT_TRUE(live.ok()) << live.status().message();
  recording::internal::Encoder e(false);
  auto objects = [&](double t) {
    e.Reset();
    e.Header(t, 0, "map");
    e.Put<uint32_t>(1);
    e.Put<int64_t>(5);
    e.Str("car");
    for (double v : {12.0, 5.0, 1.8, 4.0}) e.Put<double>(v);
  };
  LiveInput in;
  const std::string odef = recording::internal::TrackedObjectArrayDef(false);
  objects(10.0);
  ASSERT_TRUE(live->Decode(2, "heed_msgs/TrackedObjectArray", odef, e.bytes(), 0, &in).ok());
  EXPECT_TRUE(in.step.empty());  // no ego pose yet: cannot be placed
  e.Reset();
  e.Header(10.0, 0, "map");
  e.Str("base_link");
  e.Pose(2.0, 5.0, 0, 0, std::sin(M_PI / 4), std::cos(M_PI / 4));  // heading +90 deg
  for (int i = 0; i < 36 + 6 + 36; ++i) e.Put<double>(0);
  ASSERT_TRUE(live->Decode(1, "nav_msgs/Odometry", recording::internal::OdometryDef(false), e.bytes(), 0,
                           &in).ok());
  ASSERT_EQ(in.type, LiveInput::Type::kEgo);
  objects(10.1);
  ASSERT_TRUE(live->Decode(2, "heed_msgs/TrackedObjectArray", odef, e.bytes(), 0, &in).ok());
  ASSERT_EQ(in.step.size(), 1u);
  // 10 m east of the ego, which faces north: 10 m to its right.
  EXPECT_NEAR(in.step[0].x_m, 0.0, 1e-9);
  EXPECT_NEAR(in.step[0].y_m, -10.0, 1e-9);
}

}  // namespace
}  // namespace heed::ingest
