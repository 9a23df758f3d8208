// Recordings (docs/method.md M10): ROS 1 bags and ROS 2 MCAP files / rosbag2 folders, read as a
// stream of raw messages with the definitions the file carries. No ROS runtime needed.
// The containers (bag.h, mcap.h) implement Recording; message.h decodes the payloads.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "heed/core/status.h"

namespace heed::recording {

enum class WireFormat : uint8_t {
  kRos1,  // ROS 1 serialization (little endian, no alignment, uint32 length-prefixed strings)
  kCdr,   // ROS 2 CDR (XCDR1 with its 4-byte encapsulation header, ROS 2 alignment)
};

// One topic: a ROS 1 topic (all its connections) or an MCAP channel.
struct TopicInfo {
  std::string name;        // "/odom"
  std::string type;        // "nav_msgs/Odometry" (ROS 1) or "nav_msgs/msg/Odometry" (ROS 2)
  WireFormat format = WireFormat::kRos1;
  std::string definition;  // ROS 1 message_definition / MCAP ros2msg schema text
  std::string md5sum;      // ROS 1 only
  uint64_t message_count = 0;     // from the index / summary, or counted by a scan at open
  int64_t first_log_time_ns = 0;  // 0/0 when the topic has no messages
  int64_t last_log_time_ns = 0;
  // MCAP only: "<message_encoding>/<schema_encoding>" as the file gives them ("cdr/ros2msg",
  // "json/jsonschema", "json/" schemaless, "protobuf/protobuf"). Empty for ROS 1. json and
  // protobuf channels are read as CDR under a ros2msg `definition` heed synthesizes from
  // their schema (mcap.h), so `format` is kCdr for them.
  std::string encoding;
  // Why the messages cannot be decoded ("" = they can), one line starting "topic /x: ",
  // e.g. "topic /x: message encoding 'a' (schema encoding 'c') is not supported (ros1, cdr,
  // json, protobuf are)". Selecting such a topic in Read() returns this error (path first).
  std::string undecodable;
};

// One message as stored. `data` is valid only during the sink call (it points into a
// decompressed chunk or a read buffer); decode it there or copy what you keep.
struct RawMessage {
  uint32_t topic = 0;       // index into Recording::topics()
  int64_t log_time_ns = 0;  // ROS 1 record time / MCAP log_time
  std::span<const uint8_t> data;
  uint32_t sequence = 0;         // MCAP only (0 for ROS 1): the Message record's sequence
  int64_t publish_time_ns = 0;   // MCAP only (0 for ROS 1): its publish_time
};

struct ReadSummary {
  uint64_t messages = 0;  // messages passed to the sink
};

// Returning a non-ok Status from the sink stops the read and is returned as is.
using MessageSink = std::function<Status(const RawMessage&)>;

class Recording {
 public:
  virtual ~Recording() = default;
  // The path as given (file or folder), used as the prefix of every message.
  virtual const std::string& path() const = 0;
  virtual const std::vector<TopicInfo>& topics() const = 0;
  // Warnings found while opening (e.g. "no index: scanned"), one line each, no path prefix.
  virtual const std::vector<std::string>& warnings() const = 0;
  // Every message of the topics whose `selected[topic]` is true (all when `selected` is
  // empty), in log-time order (ties in file order). Memory is bounded by the chunk size, not
  // the file size. Errors (truncation, a corrupt chunk, a CRC mismatch) name the path and the
  // byte offset or chunk; for a bag read by scanning, a cut at the end is a warning (added to
  // warnings()) and the messages before it are delivered.
  virtual Result<ReadSummary> Read(const std::vector<bool>& selected, const MessageSink& sink) = 0;
  // Index of a topic by name, or -1.
  int FindTopic(const std::string& name) const;
};

// Opens by content: a ROS 1 bag (file starting "#ROSBAG V2.0"), an MCAP file (magic
// "\x89MCAP0\r\n"), a rosbag2 folder (metadata.yaml + its files, split files read in time
// order) or a folder of .mcap files without metadata.yaml (one recording in time order).
// Errors: missing path -> kIo; not a recording / unsupported -> kInvalidInput.
Result<std::unique_ptr<Recording>> OpenRecording(const std::string& path);
// The same with the readers' options (limits against hostile files: mcap.h, bag.h).
struct McapReaderOptions;
struct BagReaderOptions;
Result<std::unique_ptr<Recording>> OpenRecording(const std::string& path,
                                                 const McapReaderOptions& mcap,
                                                 const BagReaderOptions& bag);
// True when `path` looks like a recording (a .bag/.mcap file, or a folder with metadata.yaml
// or .mcap files and no head.csv) rather than a drive folder.
bool IsRecordingPath(const std::string& path);

}  // namespace heed::recording
