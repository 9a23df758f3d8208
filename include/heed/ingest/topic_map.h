// The topic map (docs/method.md M10): which topic of a recording plays which role of a drive
// (head, ego, objects), read from a YAML file given as `--topics FILE`.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "heed/core/config_file.h"
#include "heed/core/drive.h"
#include "heed/core/geometry.h"
#include "heed/core/status.h"

namespace heed::ingest {

struct HeadRole {
  std::string pose;    // geometry_msgs/PoseStamped | QuaternionStamped
  std::string images;  // sensor_msgs/Image | CompressedImage -> the head-pose stage
  // `headpose:` options as `heed headpose` takes them (option name without "--" -> value).
  std::map<std::string, std::string> headpose;
  bool named() const { return !pose.empty() || !images.empty(); }
};

struct EgoRole {
  // nav_msgs/Odometry | geometry_msgs/PoseStamped | PoseWithCovarianceStamped |
  // tf2_msgs/TFMessage (then `parent` and `child` name the frames of the chain).
  std::string pose;
  std::string parent, child;
  // Or: sensor_msgs/NavSatFix projected into the local east-north plane about the first fix
  // (geo.h) with the heading from a sensor_msgs/Imu's orientation (yaw).
  std::string fix, imu;
  // The IMU's mounting, base_link <- imu (its orientation is world <- imu; the heading is the
  // yaw of world <- imu <- base_link): Z-Y-X angles given in the map (`imu_mount_rpy_deg:
  // [roll, pitch, yaw]`), or from /tf_static (`imu_mount: tf`: base_link <- the Imu's
  // header.frame_id, or `{parent, child}`). Default: mounted as the vehicle (identity).
  enum class ImuMount { kNone, kAngles, kTf } imu_mount = ImuMount::kNone;
  double imu_mount_rpy_deg[3] = {0, 0, 0};
  std::string imu_parent = "base_link", imu_child;  // kTf; child "" = the Imu's frame_id
  bool named() const { return !pose.empty() || !fix.empty(); }
};

struct ObjectFields {
  std::string id, cls, x, y, width, length;  // dot paths into each element ("" = not mapped)
};

// The fields of one 2D box (pixels): corners (x_min..y_max) or centre and size
// (x_center, y_center, width, height); class and score optional paths too.
struct BoxFields {
  std::string cls, score;
  std::string x_min, y_min, x_max, y_max;
  std::string x_center, y_center, width, height;
  bool centre_form() const { return !x_center.empty(); }
};

// How the cloud's points reach the camera or the vehicle frame: from /tf_static (the frames
// named here, or "" = the messages' header.frame_id: the CameraInfo's for the camera, the
// cloud's for the lidar, `vehicle_frame` for the vehicle), or a fixed 4x4 matrix (row major,
// target_from_lidar) given in the topic map.
struct LidarTransform {
  bool from_tf = true;
  std::string parent, child;
  std::array<double, 16> matrix{};
};

// 2D boxes + sensor_msgs/PointCloud2 + sensor_msgs/CameraInfo -> `heed localise` -> the tracker.
struct BoxCloudRole {
  std::string boxes, cloud, camera_info;  // topics ("" = this source is not used)
  BoxFields fields;
  LidarTransform lidar_to_camera, lidar_to_vehicle;
  std::string vehicle_frame = "base_link";
  double max_cloud_offset_s = 0.05;  // a box message pairs with the nearest cloud within this
  double ground_z_m = -1.65;         // as `heed localise --ground-z`
  double min_score = 0.0;            // boxes scoring below are ignored (`--min-score`)
  bool named() const { return !boxes.empty(); }
};

struct ObjectsRole {
  std::string topic;
  std::string array;  // field holding the list; "" = one object per message
  ObjectFields fields;
  std::map<std::string, std::string> class_map;  // label as text -> class name (M2)
  enum class Frame { kVehicle, kMap } frame = Frame::kVehicle;
  bool tracked = true;  // false: detections without ids, run through the GM-PHD tracker
  BoxCloudRole box_cloud;  // instead of `topic`: boxes localised in a point cloud (untracked)
  bool named() const { return !topic.empty() || box_cloud.named(); }
};

// Defaults for the drive keys of drive.yaml (M2) that a recording's own STEM.yaml does not set.
struct DriveDefaults {
  std::optional<std::string> drive, driver;
  std::optional<Vec2> eye_point_m;
  std::optional<std::vector<LapInterval>> laps;
};

struct TopicMap {
  std::string path;  // the file, for messages
  HeadRole head;
  EgoRole ego;
  ObjectsRole objects;
  DriveDefaults defaults;
};

// Errors name the file and the key ("topics.yaml: key 'objects.fields.x': ...").
// Files over options.max_yaml_bytes (default 4 MiB) are refused before parsing.
Result<TopicMap> ParseTopicMap(const std::string& yaml_text, const std::string& path,
                               const ConfigFileOptions& options = {});
Result<TopicMap> ReadTopicMap(const std::string& path, const ConfigFileOptions& options = {});

}  // namespace heed::ingest
