// Serialization of a few messages for the recordings heed writes (simulate) and the tests:
// ROS 1 serialization or ROS 2 CDR (used by heed_ingest's drive_recording and the tests).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace heed::recording::internal {

// Little endian; CDR with its encapsulation header and alignment.
class Encoder {
 public:
  explicit Encoder(bool cdr) : cdr_(cdr) { Reset(); }
  void Reset() {
    b_.clear();
    if (cdr_) b_ = {0x00, 0x01, 0x00, 0x00};
  }
  template <typename T>
  void Put(T v) {
    if (cdr_) {
      while ((b_.size() - 4) % sizeof(T) != 0) b_.push_back(0);
    }
    uint8_t raw[sizeof(T)];
    std::memcpy(raw, &v, sizeof(T));
    b_.insert(b_.end(), raw, raw + sizeof(T));
  }
  void Str(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + (cdr_ ? 1 : 0)));
    b_.insert(b_.end(), s.begin(), s.end());
    if (cdr_) b_.push_back(0);
  }
  // std_msgs/Header at time t.
  void Header(double t, uint32_t seq, const std::string& frame) {
    const double sec = std::floor(t);
    const auto nsec = static_cast<uint32_t>(
        std::min(999999999.0, std::max(0.0, std::nearbyint((t - sec) * 1e9))));
    if (!cdr_) Put<uint32_t>(seq);
    if (cdr_) {
      Put<int32_t>(static_cast<int32_t>(sec));
    } else {
      Put<uint32_t>(static_cast<uint32_t>(sec));
    }
    Put<uint32_t>(nsec);
    Str(frame);
  }
  void Pose(double x, double y, double qx, double qy, double qz, double qw) {
    for (double v : {x, y, 0.0, qx, qy, qz, qw}) Put<double>(v);
  }
  // Raw bytes (a uint8[] payload after its length).
  void Bytes(const void* data, size_t n) {
    const auto* p = static_cast<const uint8_t*>(data);
    b_.insert(b_.end(), p, p + n);
  }
  std::span<const uint8_t> bytes() const { return b_; }

 private:
  bool cdr_;
  std::vector<uint8_t> b_;
};

// Message definitions; ROS 2 schemas name "pkg/msg/Type" and use builtin_interfaces/Time.
inline constexpr const char* kSep =
    "================================================================================\n";

inline std::string HeaderDef(bool ros2) {
  if (ros2) {
    return std::string(kSep) + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring "
           "frame_id\n" + kSep + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
  }
  return std::string(kSep) + "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n";
}
inline std::string PoseDef() {
  return std::string(kSep) + "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n" +
         kSep + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" + kSep +
         "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
}
inline std::string PoseStampedDef(bool ros2) {
  return "std_msgs/Header header\ngeometry_msgs/Pose pose\n" + HeaderDef(ros2) + PoseDef();
}
inline std::string OdometryDef(bool ros2) {
  return "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
         "geometry_msgs/TwistWithCovariance twist\n" +
         HeaderDef(ros2) + kSep +
         "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n" + PoseDef() +
         kSep + "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n" +
         kSep + "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n" + kSep +
         "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
}
inline std::string TfMessageDef(bool ros2) {
  return "geometry_msgs/TransformStamped[] transforms\n" + std::string(kSep) +
         "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
         "geometry_msgs/Transform transform\n" +
         HeaderDef(ros2) + kSep +
         "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n" + kSep +
         "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n" + kSep +
         "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
}
inline std::string TrackedObjectArrayDef(bool ros2) {
  return "# Objects of one perception time step, vehicle frame (heed simulate)\n"
         "std_msgs/Header header\nheed_msgs/TrackedObject[] objects\n" +
         HeaderDef(ros2) + kSep +
         "MSG: heed_msgs/TrackedObject\nint64 id\nstring label\nfloat64 x\nfloat64 y\n"
         "float64 width\nfloat64 length\n";
}

}  // namespace heed::recording::internal
