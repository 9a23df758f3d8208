// The roles of a topic map (docs/method.md M10) read one message at a time as they arrive, for the
// live monitor (M11): each message is decoded with the definition its publisher announced (a
// ROS 1 connection header's `type` and `message_definition`), no generated code. Supported
// live: head.pose (geometry_msgs/PoseStamped | QuaternionStamped), ego.pose (nav_msgs/Odometry |
// geometry_msgs/PoseStamped | PoseWithCovarianceStamped) and objects with `tracked: true`
// (frame vehicle, or map converted with the latest ego pose received, never a later one).
// No ROS runtime here: the node (heed/ros/monitor_node.h) hands over the bytes.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/ingest/topic_map.h"

namespace heed::ingest {

enum class LiveRole : uint8_t { kHead = 0, kEgo = 1, kObjects = 2 };
const char* LiveRoleName(LiveRole r);  // "head.pose", "ego.pose", "objects"

// One input for the monitor.
struct LiveInput {
  enum class Type : uint8_t { kNone = 0, kHead = 1, kEgo = 2, kStep = 3 } type = Type::kNone;
  double t = 0.0;  // header.stamp when the message has a std_msgs/Header and it is not 0,
                   // else the receipt time
  HeadSample head;
  EgoPose ego;
  std::vector<Detection> step;  // every object of one message (one perception step)
};

class LiveRoles {
 public:
  // Errors name the topic map and the role that cannot be followed live.
  static Result<LiveRoles> Create(const TopicMap& map);

  struct TopicRole {
    std::string topic;
    LiveRole role;
  };
  // The topics to subscribe to.
  const std::vector<TopicRole>& topics() const { return topics_; }

  // Decodes one message of topics()[index] whose publisher announced `type` and `definition`
  // (parsed once per distinct pair). `receipt_s`: the time of a message without a header
  // stamp. out->type is kNone when the message gives no input (a non-finite pose: missing).
  // Errors (a type that cannot play the role, a definition that does not parse, bytes that do
  // not decode) name the topic and the type; the caller decides whether to go on.
  Status Decode(size_t index, const std::string& type, const std::string& definition,
                std::span<const uint8_t> data, double receipt_s, LiveInput* out);

 private:
  struct Reader;
  std::vector<TopicRole> topics_;
  std::vector<std::shared_ptr<Reader>> readers_;  // one per topic
  ObjectsRole objects_;
  bool have_ego_ = false;
  EgoPose ego_;  // latest, for objects in the map frame
};

}  // namespace heed::ingest
