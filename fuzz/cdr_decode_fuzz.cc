// ROS 2 CDR message bytes (the first input byte picks the schema) through Decode, AppendJson and
// a FieldReader, cross-checked (fuzz/decode_fuzz_util.h).
#include "fuzz/decode_fuzz_util.h"

namespace {

constexpr char kSep[] =
    "================================================================================\n";

const std::string kHeader = std::string(kSep) +
                            "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\n"
                            "string frame_id\n" + kSep +
                            "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

const std::string kOdometry =
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n" + kHeader + kSep +
    "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n" + kSep +
    "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n" + kSep +
    "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n" + kSep +
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n" +
    kSep + "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n" +
    kSep + "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n" + kSep +
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

const std::string kPointCloud2 =
    "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n"
    "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n" +
    kHeader + kSep +
    "MSG: sensor_msgs/PointField\nuint8 INT8    = 1\nuint8 FLOAT32 = 7\nstring name\n"
    "uint32 offset\nuint8  datatype\nuint32 count\n";

const std::string kTracks =
    "std_msgs/Header header\nheed_fuzz/Track[<=8] objects\nint16[] codes\n"
    "wstring comment\nbuiltin_interfaces/Duration age\n" + kHeader + kSep +
    "MSG: builtin_interfaces/Duration\nint32 sec\nuint32 nanosec\n" + kSep +
    "MSG: heed_fuzz/Track\nuint64 id\nstring<=16 label\nfloat32 x\nfloat64 y\nint8[3] flags\n"
    "string[<=4] notes\nbool valid\nint32[<=5] hist\n";

const std::vector<heed::fuzz::CompiledCase>& Cases() {
  static const auto cases = heed::fuzz::CompileCases(
      {{"nav_msgs/msg/Odometry", kOdometry.c_str(),
        {{"header.stamp.sec", "header.stamp.nanosec", "header.frame_id", "pose.pose.position.x",
          "pose.covariance[35]", "twist.twist.angular.z"}, "", {}}},
       {"sensor_msgs/msg/PointCloud2", kPointCloud2.c_str(),
        {{"header.stamp.sec", "height", "width", "point_step"}, "fields",
         {"name", "offset", "datatype", "count"}}},
       {"heed_fuzz/msg/Tracks", kTracks.c_str(),
        {{"header.frame_id", "age.nanosec"}, "objects", {"id", "label", "x", "y", "flags[2]"}}}},
      heed::recording::WireFormat::kCdr);
  return cases;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return heed::fuzz::RunDecodeCase(Cases(), heed::recording::WireFormat::kCdr, data, size);
}
