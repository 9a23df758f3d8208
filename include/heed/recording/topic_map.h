// The topic map (METHOD.md M10): which topic of a recording plays which role of a drive
// (head, ego, objects), read from a YAML file given as `--topics FILE`.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/geometry.h"
#include "heed/core/status.h"

namespace heed::recording {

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
  bool named() const { return !pose.empty() || !fix.empty(); }
};

struct ObjectFields {
  std::string id, cls, x, y, width, length;  // dot paths into each element ("" = not mapped)
};

struct ObjectsRole {
  std::string topic;
  std::string array;  // field holding the list; "" = one object per message
  ObjectFields fields;
  std::map<std::string, std::string> class_map;  // label as text -> class name (M2)
  enum class Frame { kVehicle, kMap } frame = Frame::kVehicle;
  bool tracked = true;  // false: detections without ids, run through the GM-PHD tracker
  bool named() const { return !topic.empty(); }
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
Result<TopicMap> ParseTopicMap(const std::string& yaml_text, const std::string& path);
Result<TopicMap> ReadTopicMap(const std::string& path);

}  // namespace heed::recording
