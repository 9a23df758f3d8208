#include "heed/ingest/to_drive.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include <unistd.h>

#include "heed/io/drive_folder.h"
#include "heed/tracking/track_detections.h"
#include "heed/recording/ros_encoder.h"

namespace heed::ingest {
namespace {

using namespace heed::recording;  // NOLINT(google-build-using-namespace): messages built with the codec

using recording::internal::Encoder;
constexpr double kPi = std::numbers::pi;

// A recording held in memory, messages in log-time order as given.
class MemoryRecording : public Recording {
 public:
  explicit MemoryRecording(bool ros2) : ros2_(ros2) {}
  int AddTopic(const std::string& name, const std::string& type, const std::string& def) {
    TopicInfo t;
    t.name = name;
    t.type = ros2_ ? type.substr(0, type.find('/')) + "/msg" + type.substr(type.find('/')) : type;
    t.format = ros2_ ? WireFormat::kCdr : WireFormat::kRos1;
    t.definition = def;
    topics_.push_back(t);
    return static_cast<int>(topics_.size()) - 1;
  }
  void Add(int topic, double log_t, const Encoder& e) {
    const auto b = e.bytes();
    messages_.push_back({static_cast<uint32_t>(topic), static_cast<int64_t>(log_t * 1e9),
                         std::vector<uint8_t>(b.begin(), b.end())});
    auto& t = topics_[static_cast<size_t>(topic)];
    if (t.message_count++ == 0) t.first_log_time_ns = messages_.back().ns;
    t.last_log_time_ns = messages_.back().ns;
  }
  const std::string& path() const override { return path_; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }
  Result<ReadSummary> Read(const std::vector<bool>& selected, const MessageSink& sink) override {
    ReadSummary s;
    for (const auto& m : messages_) {
      if (!selected.empty() && !selected[m.topic]) continue;
      RawMessage r;
      r.topic = m.topic;
      r.log_time_ns = m.ns;
      r.data = m.data;
      HEED_RETURN_IF_ERROR(sink(r));
      ++s.messages;
    }
    return s;
  }
  bool ros2() const { return ros2_; }

 private:
  struct Msg {
    uint32_t topic;
    int64_t ns;
    std::vector<uint8_t> data;
  };
  bool ros2_;
  std::string path_ = "mem.bag";
  std::vector<TopicInfo> topics_;
  std::vector<std::string> warnings_;
  std::vector<Msg> messages_;
};

// Quaternion of Z-Y-X angles.
struct Q {
  double x, y, z, w;
};
Q FromEuler(double yaw, double pitch, double roll) {
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2), cp = std::cos(pitch / 2),
               sp = std::sin(pitch / 2), cr = std::cos(roll / 2), sr = std::sin(roll / 2);
  return {sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
          cr * cp * cy + sr * sp * sy};
}

void PoseStamped(Encoder* e, double t, double x, double y, Q q) {
  e->Reset();
  e->Header(t, 0, "base_link");
  e->Pose(x, y, q.x, q.y, q.z, q.w);
}

void Odometry(Encoder* e, double t, double x, double y, double heading, double speed) {
  e->Reset();
  e->Header(t, 0, "map");
  e->Str("base_link");
  e->Pose(x, y, 0, 0, std::sin(heading / 2), std::cos(heading / 2));
  for (int i = 0; i < 36; ++i) e->Put<double>(0);
  for (double v : {speed, 0.0, 0.0, 0.0, 0.0, 0.0}) e->Put<double>(v);
  for (int i = 0; i < 36; ++i) e->Put<double>(0);
}

struct Obj {
  int64_t id;
  std::string label;
  double x, y, w, l;
};
void Objects(Encoder* e, double t, const std::vector<Obj>& objs) {
  e->Reset();
  e->Header(t, 0, "base_link");
  e->Put<uint32_t>(static_cast<uint32_t>(objs.size()));
  for (const Obj& o : objs) {
    e->Put<int64_t>(o.id);
    e->Str(o.label);
    for (double v : {o.x, o.y, o.w, o.l}) e->Put<double>(v);
  }
}

const char* kMap = R"(
head: {pose: /head}
ego: {pose: /odom}
objects:
  topic: /objects
  array: objects
  fields: {id: id, class: label, x: x, y: y, width: width, length: length}
  class_map: {"7": pedestrian}
)";

// A small drive in either wire format.
std::unique_ptr<MemoryRecording> SmallDrive(bool ros2, int scans = 10) {
  auto rec = std::make_unique<MemoryRecording>(ros2);
  const int head = rec->AddTopic("/head", "geometry_msgs/PoseStamped", recording::internal::PoseStampedDef(ros2));
  const int odom = rec->AddTopic("/odom", "nav_msgs/Odometry", recording::internal::OdometryDef(ros2));
  const int obj = rec->AddTopic("/objects", "heed_msgs/TrackedObjectArray",
                                recording::internal::TrackedObjectArrayDef(ros2));
  Encoder e(ros2);
  for (int i = 0; i < scans; ++i) {
    const double t = 1600000000.0 + 0.1 * i;
    Odometry(&e, t, 0.2 * i, 1.0, 0.25, 5.5);
    rec->Add(odom, t + 0.01, e);  // log time later than the stamp: the stamp counts
    PoseStamped(&e, t + 0.05, 0, 0, FromEuler(0.3, -0.2, 0.1));
    rec->Add(head, t + 0.05, e);
    Objects(&e, t + 0.05, {{3, "car", 10.0, -2.0, 1.8, kNaN}, {4, "7", 5.0, 1.0, 0.5, 0.5}});
    rec->Add(obj, t + 0.06, e);
  }
  return rec;
}

class ToDriveBothFormats : public ::testing::TestWithParam<bool> {};

TEST_P(ToDriveBothFormats, ReadsHeadEgoAndObjects) {
  auto rec = SmallDrive(GetParam());
  auto map = ParseTopicMap(kMap, "topics.yaml");
  ASSERT_TRUE(map.ok()) << map.status().message();
  auto d = ToDrive(*rec, *map);
  ASSERT_TRUE(d.ok()) << d.status().message();
  ASSERT_EQ(d->drive.ego.size(), 10u);
  ASSERT_EQ(d->drive.head.size(), 10u);
  ASSERT_EQ(d->drive.objects.size(), 20u);
  EXPECT_EQ(d->messages, 30u);
  const EgoPose& e = d->drive.ego[3];
  EXPECT_NEAR(e.t, 1600000000.3, 1e-6);
  EXPECT_NEAR(e.x_m, 0.6, 1e-12);
  EXPECT_NEAR(e.heading_rad, 0.25, 1e-12);
  EXPECT_DOUBLE_EQ(e.speed_mps, 5.5);
  const HeadSample& h = d->drive.head[0];
  EXPECT_NEAR(h.t, 1600000000.05, 1e-6);
  EXPECT_NEAR(h.yaw_deg, 0.3 * 180 / kPi, 1e-9);
  EXPECT_NEAR(h.pitch_deg, 0.2 * 180 / kPi, 1e-9);  // REP 103 pitch -0.2 = head up 0.2
  EXPECT_NEAR(h.roll_deg, 0.1 * 180 / kPi, 1e-9);
  const Detection& a = d->drive.objects[0];
  EXPECT_EQ(a.cls, ObjectClass::kVehicle);
  EXPECT_EQ(a.id, 3);
  EXPECT_DOUBLE_EQ(a.x_m, 10.0);
  EXPECT_DOUBLE_EQ(a.width_m, 1.8);
  EXPECT_TRUE(std::isnan(a.length_m));  // a NaN size counts as missing
  EXPECT_EQ(d->drive.objects[1].cls, ObjectClass::kPedestrian);  // class_map
}

INSTANTIATE_TEST_SUITE_P(Ros1AndCdr, ToDriveBothFormats, ::testing::Values(false, true));

TEST(ToDrive, MapFrameObjectsAreConvertedWithTheEgoPose) {
  auto rec = SmallDrive(false);
  auto map = ParseTopicMap(std::string(kMap) + "  frame: map\n", "topics.yaml");
  ASSERT_TRUE(map.ok()) << map.status().message();
  auto d = ToDrive(*rec, *map);
  ASSERT_TRUE(d.ok()) << d.status().message();
  const Detection& o = d->drive.objects[0];
  const EgoPose p = InterpolateEgo(d->drive.ego, o.t);
  // Back to the map frame gives the recorded position.
  const double c = std::cos(p.heading_rad), s = std::sin(p.heading_rad);
  EXPECT_NEAR(p.x_m + c * o.x_m - s * o.y_m, 10.0, 1e-9);
  EXPECT_NEAR(p.y_m + s * o.x_m + c * o.y_m, -2.0, 1e-9);
}

TEST(ToDrive, UntrackedObjectsRunThroughTheTracker) {
  auto rec = SmallDrive(false, 80);
  auto map = ParseTopicMap(std::string(kMap) + "  tracked: false\n", "topics.yaml");
  ASSERT_TRUE(map.ok());
  auto d = ToDrive(*rec, *map);
  ASSERT_TRUE(d.ok()) << d.status().message();
  auto tracked = ParseTopicMap(kMap, "topics.yaml");
  auto raw = ToDrive(*SmallDrive(false, 80), *tracked);
  ASSERT_TRUE(raw.ok());
  const auto expected = tracking::TrackDetections(raw->drive.objects, raw->drive.ego,
                                                  tracking::TrackerConfig::Defaults());
  ASSERT_EQ(d->drive.objects.size(), expected.states.size());
  ASSERT_GT(expected.states.size(), 0u);
  for (size_t i = 0; i < expected.states.size(); ++i) {
    EXPECT_EQ(d->drive.objects[i].id, expected.states[i].id);
    EXPECT_DOUBLE_EQ(d->drive.objects[i].x_m, expected.states[i].x_m);
  }
}

// A transform chain map -> odom (moving) -> base_link (static offset).
TEST(ToDrive, TfChainComposesParentToChild) {
  for (const bool ros2 : {false, true}) {
    MemoryRecording rec(ros2);
    const std::string def = recording::internal::TfMessageDef(ros2);
    const int tf = rec.AddTopic("/tf", "tf2_msgs/TFMessage", def);
    const int st = rec.AddTopic("/tf_static", "tf2_msgs/TFMessage", def);
    Encoder e(ros2);
    auto tfm = [&](double t, const char* parent, const char* child, double x, double y, double yaw) {
      e.Reset();
      e.Put<uint32_t>(1);
      e.Header(t, 0, parent);
      e.Str(child);
      for (double v : {x, y, 0.0}) e.Put<double>(v);
      const Q q = FromEuler(yaw, 0, 0);
      for (double v : {q.x, q.y, q.z, q.w}) e.Put<double>(v);
    };
    tfm(100.0, "odom", "base_link", 1.0, 0.0, 0.0);
    rec.Add(st, 100.0, e);
    for (int i = 0; i < 5; ++i) {
      tfm(100.0 + i, "/map", "odom", 10.0 + i, 5.0, kPi / 2);
      rec.Add(tf, 100.0 + i, e);
      tfm(100.0 + i, "odom", "unrelated", 0, 0, 0);  // not on the chain: no pose
      rec.Add(tf, 100.0 + i, e);
    }
    auto map = ParseTopicMap("ego: {pose: /tf, parent: map, child: base_link}\n", "t.yaml");
    ASSERT_TRUE(map.ok());
    auto d = ToDrive(rec, *map);
    ASSERT_TRUE(d.ok()) << d.status().message();
    ASSERT_EQ(d->drive.ego.size(), 5u);
    // base_link at odom (1, 0) rotated 90 deg: map (10 + i, 5 + 1).
    EXPECT_NEAR(d->drive.ego[2].x_m, 12.0, 1e-12);
    EXPECT_NEAR(d->drive.ego[2].y_m, 6.0, 1e-12);
    EXPECT_NEAR(d->drive.ego[2].heading_rad, kPi / 2, 1e-12);
    EXPECT_DOUBLE_EQ(d->drive.ego[2].t, 102.0);
  }
}

// A recording with /fix (NavSatFix) and /imu (Imu) topics.
struct FixImuRecording {
  MemoryRecording rec{false};
  int fix = -1, imu = -1, tf_static = -1;
  Encoder e{false};
  FixImuRecording() {
    const std::string hdr = recording::internal::HeaderDef(false);
    fix = rec.AddTopic(
        "/fix", "sensor_msgs/NavSatFix",
        "std_msgs/Header header\nNavSatStatus status\nfloat64 latitude\nfloat64 longitude\n"
        "float64 altitude\nfloat64[9] position_covariance\nuint8 position_covariance_type\n" +
            hdr + recording::internal::kSep + "MSG: sensor_msgs/NavSatStatus\nint8 status\nuint16 service\n");
    imu = rec.AddTopic(
        "/imu", "sensor_msgs/Imu",
        "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] "
        "orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] "
        "angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] "
        "linear_acceleration_covariance\n" +
            hdr + recording::internal::kSep + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 "
            "z\nfloat64 w\n" + recording::internal::kSep + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 "
            "y\nfloat64 z\n");
  }
  void Fix(double t, int8_t status, double lat, double lon) {
    e.Reset();
    e.Header(t, 0, "gps");
    e.Put<int8_t>(status);
    e.Put<uint16_t>(1);
    for (double v : {lat, lon, 0.0}) e.Put<double>(v);
    for (int i = 0; i < 9; ++i) e.Put<double>(0);
    e.Put<uint8_t>(0);
    rec.Add(fix, t, e);
  }
  void Imu(double t, Q q) {
    e.Reset();
    e.Header(t, 0, "imu_link");
    for (double v : {q.x, q.y, q.z, q.w}) e.Put<double>(v);
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < (k == 0 ? 9 : 12); ++i) e.Put<double>(0);
    }
    rec.Add(imu, t, e);
  }
};

TEST(ToDrive, FixAndImuProjectIntoTheTangentPlane) {
  FixImuRecording r;
  r.Imu(9.5, FromEuler(0.0, 0, 0));
  r.Imu(10.5, FromEuler(1.0, 0, 0));
  r.Fix(10.0, 0, 45.0, 7.0);
  r.Fix(11.0, -1, 46.0, 7.0);  // no fix: skipped
  r.Fix(12.0, 0, 45.001, 7.0);
  auto map = ParseTopicMap("ego: {fix: /fix, imu: /imu}\n", "t.yaml");
  ASSERT_TRUE(map.ok());
  auto d = ToDrive(r.rec, *map);
  ASSERT_TRUE(d.ok()) << d.status().message();
  ASSERT_EQ(d->drive.ego.size(), 2u);
  EXPECT_NEAR(d->drive.ego[0].x_m, 0.0, 1e-9);
  EXPECT_NEAR(d->drive.ego[0].heading_rad, 0.5, 1e-9);  // halfway between the IMU samples
  EXPECT_NEAR(d->drive.ego[1].y_m, 111.13295, 0.005);
  EXPECT_NEAR(d->drive.ego[1].heading_rad, 1.0, 1e-9);  // after the last IMU sample
}

// An IMU mounted rolled 90 degrees and yawed -72.6 degrees (base_link <- imu): its own yaw is
// not the heading; the mounting from the map (angles) or from /tf_static (imu_mount: tf) gives
// the vehicle's heading back.
TEST(ToDrive, ImuMountingGivesTheVehicleHeading) {
  const double roll = 90.0, yaw = -72.6;
  const double headings[2] = {0.3, 0.6};
  // world <- imu = (world <- base) * (base <- imu).
  auto world_from_imu = [&](double heading) {
    const Q w = FromEuler(heading, 0, 0), m = FromEuler(yaw * kPi / 180, 0, roll * kPi / 180);
    return Q{w.w * m.x + w.x * m.w + w.y * m.z - w.z * m.y,
             w.w * m.y - w.x * m.z + w.y * m.w + w.z * m.x,
             w.w * m.z + w.x * m.y - w.y * m.x + w.z * m.w,
             w.w * m.w - w.x * m.x - w.y * m.y - w.z * m.z};
  };
  auto make = [&](bool tf) {
    auto r = std::make_unique<FixImuRecording>();
    if (tf) {
      r->tf_static =
          r->rec.AddTopic("/tf_static", "tf2_msgs/TFMessage", recording::internal::TfMessageDef(false));
      r->e.Reset();
      r->e.Put<uint32_t>(1);
      r->e.Header(1.0, 0, "base_link");
      r->e.Str("imu_link");
      const Q m = FromEuler(yaw * kPi / 180, 0, roll * kPi / 180);
      for (double v : {0.1, 0.0, 0.3, m.x, m.y, m.z, m.w}) r->e.Put<double>(v);
      r->rec.Add(r->tf_static, 1.0, r->e);
    }
    r->Imu(10.0, world_from_imu(headings[0]));
    r->Fix(10.0, 0, 45.0, 7.0);
    r->Imu(11.0, world_from_imu(headings[1]));
    r->Fix(11.0, 0, 45.0001, 7.0);
    return r;
  };
  for (const char* extra : {"", ", imu_mount_rpy_deg: [90, 0, -72.6]", ", imu_mount: tf",
                            ", imu_mount: {parent: base_link, child: imu_link}"}) {
    const bool tf = std::string(extra).find("imu_mount:") != std::string::npos;
    auto r = make(tf);
    auto map = ParseTopicMap(std::string("ego: {fix: /fix, imu: /imu") + extra + "}\n", "t.yaml");
    ASSERT_TRUE(map.ok()) << map.status().message();
    auto d = ToDrive(r->rec, *map);
    ASSERT_TRUE(d.ok()) << d.status().message();
    ASSERT_EQ(d->drive.ego.size(), 2u);
    for (int i = 0; i < 2; ++i) {
      if (*extra == '\0') {  // as mounted: off
        EXPECT_GT(std::fabs(std::remainder(d->drive.ego[i].heading_rad - headings[i], 2 * kPi)),
                  0.5);
      } else {
        EXPECT_NEAR(d->drive.ego[i].heading_rad, headings[i], 1e-9) << extra;
      }
    }
  }
  // /tf_static without the IMU's frame, or none at all: one line naming the frames.
  auto r = make(true);
  auto map = ParseTopicMap("ego: {fix: /fix, imu: /imu, imu_mount: {child: imu}}\n", "t.yaml");
  ASSERT_TRUE(map.ok());
  auto d = ToDrive(r->rec, *map);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("no transform base_link <- imu in /tf_static"),
            std::string::npos)
      << d.status().message();
  r = make(false);
  map = ParseTopicMap("ego: {fix: /fix, imu: /imu, imu_mount: tf}\n", "t.yaml");
  d = ToDrive(r->rec, *map);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("/tf_static (ego.imu_mount) is not in the recording"),
            std::string::npos)
      << d.status().message();
}

void ExpectOneLineError(const Result<RecordingDrive>& d, std::initializer_list<const char*> parts) {
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), ErrorCode::kInvalidInput);
  const std::string& m = d.status().message();
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  for (const char* p : parts) EXPECT_NE(m.find(p), std::string::npos) << m << " lacks " << p;
}

TEST(ToDrive, Badarg) {
  auto run = [](const std::string& yaml) {
    auto map = ParseTopicMap(yaml, "t.yaml");
    EXPECT_TRUE(map.ok()) << map.status().message();
    auto rec = SmallDrive(false);
    return ToDrive(*rec, *map);
  };
  ExpectOneLineError(run("head: {pose: /nothere}\n"), {"mem.bag", "/nothere", "head.pose",
                                                      "not in the recording"});
  ExpectOneLineError(run("head: {pose: /odom}\n"),
                     {"mem.bag", "/odom", "nav_msgs/Odometry", "cannot play"});
  ExpectOneLineError(run("objects: {topic: /objects, array: objects, fields: {class: label, x: "
                         "pos.x, y: y}}\n"),
                     {"mem.bag", "/objects", "pos.x"});
  ExpectOneLineError(run("objects: {topic: /objects, array: things, fields: {class: label, x: x, "
                         "y: y}}\n"),
                     {"mem.bag", "/objects", "things"});
  MemoryRecording empty(false);
  empty.AddTopic("/head", "geometry_msgs/PoseStamped", recording::internal::PoseStampedDef(false));
  auto map = ParseTopicMap("head: {pose: /head}\n", "t.yaml");
  ExpectOneLineError(ToDrive(empty, *map), {"mem.bag", "no messages"});
}

TEST(ToDrive, UnsortedOrDuplicateTimesNameTopicAndMessage) {
  for (const double second : {1.0, 0.5}) {
    MemoryRecording rec(false);
    const int head = rec.AddTopic("/head", "geometry_msgs/PoseStamped",
                                  recording::internal::PoseStampedDef(false));
    Encoder e(false);
    PoseStamped(&e, 1.0, 0, 0, FromEuler(0, 0, 0));
    rec.Add(head, 1.0, e);
    PoseStamped(&e, second, 0, 0, FromEuler(0, 0, 0));
    rec.Add(head, 1.0, e);
    auto map = ParseTopicMap("head: {pose: /head}\n", "t.yaml");
    ExpectOneLineError(ToDrive(rec, *map), {"mem.bag: topic /head message 1",
                                            second == 1.0 ? "duplicate time" : "goes backwards"});
  }
}

TEST(ToDrive, FolderFilesReadBackToTheSameDrive) {
  auto rec = SmallDrive(true);
  auto map = ParseTopicMap(kMap, "topics.yaml");
  auto d = ToDrive(*rec, *map);
  ASSERT_TRUE(d.ok()) << d.status().message();
  d->drive.meta.drive = "small";
  d->drive.meta.laps = {{1, 1600000000.123456789, 1600000000.9}};
  const auto dir = std::filesystem::temp_directory_path() / "heed_to_drive_roundtrip";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  for (const auto& [name, content] : DriveFolderFiles(*d)) {
    std::ofstream(dir / name) << content;
  }
  auto back = io::ReadDriveFolder(dir.string());
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->head.size(), d->drive.head.size());
  for (size_t i = 0; i < back->head.size(); ++i) {
    EXPECT_EQ(back->head[i].t, d->drive.head[i].t);
    EXPECT_EQ(back->head[i].yaw_deg, d->drive.head[i].yaw_deg);
    EXPECT_EQ(back->head[i].pitch_deg, d->drive.head[i].pitch_deg);
  }
  ASSERT_EQ(back->objects.size(), d->drive.objects.size());
  for (size_t i = 0; i < back->objects.size(); ++i) {
    EXPECT_EQ(back->objects[i].x_m, d->drive.objects[i].x_m);
    EXPECT_EQ(back->objects[i].cls, d->drive.objects[i].cls);
    EXPECT_EQ(std::isnan(back->objects[i].length_m), std::isnan(d->drive.objects[i].length_m));
  }
  ASSERT_EQ(back->ego.size(), d->drive.ego.size());
  for (size_t i = 0; i < back->ego.size(); ++i) {
    EXPECT_EQ(back->ego[i].heading_rad, d->drive.ego[i].heading_rad);
    EXPECT_EQ(back->ego[i].speed_mps, d->drive.ego[i].speed_mps);
  }
  EXPECT_EQ(back->meta.drive, "small");
  ASSERT_EQ(back->meta.laps.size(), 1u);
  EXPECT_EQ(back->meta.laps[0].start, 1600000000.123456789);
  std::filesystem::remove_all(dir);
}

// The drive keys of a recording (M10): STEM.yaml beside it, read once; each key it sets replaces
// the topic map's default, each it leaves out keeps it; no file: the defaults, the stem as name.
TEST(RecordingMeta, OwnKeysReplaceTheMapsDefaultsOthersStay) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("heed_meta_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  DriveDefaults defaults;
  defaults.driver = "D";
  defaults.eye_point_m = Vec2{0.5, 0.4};
  defaults.laps = std::vector<LapInterval>{{1, 0.0, 10.0}};
  const std::string rec = (dir / "run7.bag").string();
  auto m = ReadRecordingMeta(rec, defaults);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->drive, "run7");
  EXPECT_EQ(m->driver, "D");
  EXPECT_EQ(m->eye_point_m.x, 0.5);
  ASSERT_EQ(m->laps.size(), 1u);
  std::ofstream(dir / "run7.yaml") << "drive: north_loop\nlaps:\n  - {lap: 2, start: 5, end: 9}\n";
  m = ReadRecordingMeta(rec, defaults);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->drive, "north_loop");
  EXPECT_EQ(m->driver, "D");  // not in the file: the map's default
  EXPECT_EQ(m->eye_point_m.y, 0.4);
  ASSERT_EQ(m->laps.size(), 1u);
  EXPECT_EQ(m->laps[0].lap, 2);
  EXPECT_EQ(m->laps[0].start, 5.0);
  std::ofstream(dir / "run7.yaml") << "drive: [oops\n";
  m = ReadRecordingMeta(rec, defaults);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("run7.yaml"), std::string::npos) << m.status().message();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace heed::ingest
