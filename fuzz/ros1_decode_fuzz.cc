// ROS 1 message bytes (the first input byte picks the schema) through Decode, AppendJson and a
// FieldReader, cross-checked (fuzz/decode_fuzz_util.h).
#include "fuzz/decode_fuzz_util.h"

namespace {

constexpr char kSep[] =
    "================================================================================\n";

const std::string kHeader = std::string(kSep) +
                            "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n";

const std::string kOdometry =
    "Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n" + kHeader + kSep +
    "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n" + kSep +
    "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n" + kSep +
    "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" + kSep +
    "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n" + kSep +
    "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n" + kSep +
    "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n" + kSep +
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

const std::string kPointCloud2 =
    "Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\n"
    "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n" + kHeader + kSep +
    "MSG: sensor_msgs/PointField\nuint8 INT8    = 1\nuint8 FLOAT32 = 7\nstring name\n"
    "uint32 offset\nuint8  datatype\nuint32 count\n";

const std::string kTracks =
    "Header header\nheed_fuzz/Track[] objects\ntime[2] window\nduration age\nint16[] codes\n" +
    kHeader + kSep +
    "MSG: heed_fuzz/Track\nuint32 id\nstring label\nfloat32 x\nfloat64 y\nint8[3] flags\n"
    "string[] notes\nbool valid\n";

const std::vector<heed::fuzz::CompiledCase>& Cases() {
  static const auto cases = heed::fuzz::CompileCases(
      {{"nav_msgs/Odometry", kOdometry.c_str(),
        {{"header.stamp", "header.frame_id", "pose.pose.position.x", "pose.covariance[35]",
          "twist.twist.angular.z"}, "", {}}},
       {"sensor_msgs/PointCloud2", kPointCloud2.c_str(),
        {{"header.stamp.sec", "height", "width", "point_step"}, "fields",
         {"name", "offset", "datatype", "count"}}},
       {"heed_fuzz/Tracks", kTracks.c_str(),
        {{"header.seq", "header.stamp.nsec"}, "objects", {"id", "label", "x", "y", "flags[2]"}}}},
      heed::recording::WireFormat::kRos1);
  return cases;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return heed::fuzz::RunDecodeCase(Cases(), heed::recording::WireFormat::kRos1, data, size);
}
