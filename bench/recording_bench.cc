// Message decoding (docs/method.md M10): what one message costs the role mapping (FieldReader: a
// few fields straight from the wire bytes) and `heed inspect` (Decode: the Value tree; +JSON),
// on nav_msgs/Odometry (the ego pose: stamp, position, orientation) in ROS 1 and CDR, and on a
// tracked-objects message of 20 objects (5 fields each).
#include <benchmark/benchmark.h>

#include <cstring>
#include <string>
#include <vector>

#include "heed/recording/message.h"

namespace {

using namespace heed::recording;  // NOLINT(google-build-using-namespace)

// A minimal serializer (ROS 1, or CDR_LE with its alignment).
class Writer {
 public:
  explicit Writer(bool cdr) : cdr_(cdr) {
    if (cdr_) bytes = {0, 1, 0, 0};
  }
  template <typename T>
  Writer& Put(T v) {
    if (cdr_) {
      while ((bytes.size() - 4) % sizeof(T) != 0) bytes.push_back(0);
    }
    const size_t at = bytes.size();
    bytes.resize(at + sizeof(T));
    std::memcpy(bytes.data() + at, &v, sizeof(T));
    return *this;
  }
  Writer& Str(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + (cdr_ ? 1 : 0)));
    bytes.insert(bytes.end(), s.begin(), s.end());
    if (cdr_) bytes.push_back(0);
    return *this;
  }
  std::vector<uint8_t> bytes;

 private:
  bool cdr_;
};

std::string OdometryDef(bool cdr) {
  const std::string stamp = cdr ? "builtin_interfaces/Time stamp\n" : "uint32 seq\ntime stamp\n";
  return "std_msgs/Header header\nstring child_frame_id\n"
         "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n"
         "===\nMSG: std_msgs/Header\n" +
         stamp +
         "string frame_id\n"
         "===\nMSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n"
         "===\nMSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n"
         "===\nMSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n"
         "===\nMSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n"
         "===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
         "===\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
         "===\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
}

std::vector<uint8_t> OdometryMessage(bool cdr) {
  Writer w(cdr);
  if (cdr) {
    w.Put<int32_t>(1600000000).Put<uint32_t>(5);
  } else {
    w.Put<uint32_t>(1).Put<uint32_t>(1600000000).Put<uint32_t>(5);
  }
  w.Str("odom").Str("base_link");
  for (int k = 0; k < 7 + 36 + 6 + 36; ++k) w.Put<double>(k * 0.5);
  return w.bytes;
}

const std::vector<std::string> kEgoPaths = {"header.stamp",
                                            "pose.pose.position.x",
                                            "pose.pose.position.y",
                                            "pose.pose.orientation.x",
                                            "pose.pose.orientation.y",
                                            "pose.pose.orientation.z",
                                            "pose.pose.orientation.w"};

MessageSchema Schema(const std::string& type, const std::string& def, bool cdr) {
  auto s = ParseSchema(type, def, cdr ? WireFormat::kCdr : WireFormat::kRos1);
  if (!s.ok()) std::abort();
  return *s;
}

void BM_FieldReaderOdometry(benchmark::State& state) {
  const bool cdr = state.range(0) != 0;
  const MessageSchema s = Schema("nav_msgs/Odometry", OdometryDef(cdr), cdr);
  auto r = FieldReader::Compile(s, {kEgoPaths, "", {}});
  if (!r.ok()) std::abort();
  const auto msg = OdometryMessage(cdr);
  FieldReader::Output out;
  for (auto _ : state) {
    if (!r->Read(msg, &out).ok()) std::abort();
    benchmark::DoNotOptimize(out.values.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(cdr ? "CDR" : "ROS 1");
}
BENCHMARK(BM_FieldReaderOdometry)->Arg(0)->Arg(1);

void BM_DecodeOdometry(benchmark::State& state) {
  const bool cdr = state.range(0) != 0;
  const MessageSchema s = Schema("nav_msgs/Odometry", OdometryDef(cdr), cdr);
  const auto msg = OdometryMessage(cdr);
  for (auto _ : state) {
    auto v = Decode(s, msg);
    benchmark::DoNotOptimize(v);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(cdr ? "CDR" : "ROS 1");
}
BENCHMARK(BM_DecodeOdometry)->Arg(0)->Arg(1);

void BM_DecodeJsonOdometry(benchmark::State& state) {
  const bool cdr = state.range(0) != 0;
  const MessageSchema s = Schema("nav_msgs/Odometry", OdometryDef(cdr), cdr);
  const auto msg = OdometryMessage(cdr);
  std::string json;
  for (auto _ : state) {
    json.clear();
    AppendJson(*Decode(s, msg), s.format, &json);
    benchmark::DoNotOptimize(json.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(cdr ? "CDR" : "ROS 1");
}
BENCHMARK(BM_DecodeJsonOdometry)->Arg(0)->Arg(1);

const char kTracksDef[] =
    "std_msgs/Header header\nTrackedObject[] objects\n"
    "===\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"
    "===\nMSG: pkg/TrackedObject\nuint32 id\nstring label\ngeometry_msgs/Pose pose\n"
    "geometry_msgs/Vector3 dimensions\nfloat32 score\n"
    "===\nMSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n"
    "===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
    "===\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
    "===\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

void BM_FieldReaderTrackedObjects(benchmark::State& state) {
  const MessageSchema s = Schema("pkg/TrackedObjects", kTracksDef, false);
  auto r = FieldReader::Compile(
      s, {{"header.stamp"},
          "objects",
          {"id", "label", "pose.position.x", "pose.position.y", "dimensions.x"}});
  if (!r.ok()) std::abort();
  Writer w(false);
  w.Put<uint32_t>(1).Put<uint32_t>(1600000000).Put<uint32_t>(5).Str("base_link");
  const int n = static_cast<int>(state.range(0));
  w.Put<uint32_t>(static_cast<uint32_t>(n));
  for (int i = 0; i < n; ++i) {
    w.Put<uint32_t>(static_cast<uint32_t>(i)).Str(i % 3 == 0 ? "pedestrian" : "car");
    for (int k = 0; k < 10; ++k) w.Put<double>(i + k * 0.25);
    w.Put<float>(0.9f);
  }
  FieldReader::Output out;
  for (auto _ : state) {
    if (!r->Read(w.bytes, &out).ok()) std::abort();
    benchmark::DoNotOptimize(out.element_values.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_FieldReaderTrackedObjects)->Arg(20);

}  // namespace
