// Internal to heed_ingest: the topics one conversion (to_drive.cc) reads, each opened for one
// role with a compiled field reader, and the loop that hands every message to its role's
// reader (head_reader, ego_reader, objects_reader, box_cloud_reader).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/ingest/transform.h"
#include "heed/recording/message.h"
#include "heed/recording/recording.h"
#include "src/ingest/roles_internal.h"

namespace heed::ingest::internal {

// One topic read for one role.
struct Source {
  std::string role;  // "head.pose"
  int topic = -1;
  std::string topic_name, type;
  recording::MessageSchema schema;
  recording::FieldReader reader;
  recording::FieldReader::Output out;
  int time_slots = 0;  // 0: log time; 2: header.stamp.sec and .nsec (ROS 1) / .nanosec (ROS 2)
  size_t index = 0;    // message index within the topic
  bool whole = false;  // decoded whole (images, clouds, camera info), not by `reader`
  double last_t = -std::numeric_limits<double>::infinity();
  bool have_last = false;

  double Time(const recording::RawMessage& m) const {
    double t = 0;
    if (time_slots == 2) t = SecNsec(out.values[0], out.values[1]);
    // An unset stamp (0) or an unreadable one: the log time.
    if (time_slots == 0 || !std::isfinite(t) || t == 0.0) t = LogTime(m.log_time_ns);
    return t;
  }
  // Path i of the spec after the time paths.
  double Value(size_t i) const { return out.values[static_cast<size_t>(time_slots) + i]; }
};

// What a role does with one message of its topic (after `reader` read it, unless `whole`).
using Handler = std::function<Status(Source*, const recording::RawMessage&)>;

class Sources {
 public:
  explicit Sources(recording::Recording& rec) : rec_(rec) {}

  const std::string& path() const { return rec_.path(); }
  // "REC: topic T (ROLE, TYPE)" and "REC: topic T message I", the prefixes of errors.
  std::string Where(const Source& s) const;
  std::string WhereMessage(const Source& s) const;

  // Finds the topic and parses its schema; checks the type against `types` (base names, any
  // when empty). `optional`: a missing topic gives a null source instead of an error.
  Result<std::unique_ptr<Source>> Open(const std::string& role, const std::string& topic,
                                       const std::vector<std::string>& types,
                                       bool optional = false) const;
  // Compiles the reader: the time paths, then `paths`; an array with element paths.
  Status Compile(Source* s, std::vector<std::string> paths, const std::string& array = "",
                 const std::vector<std::string>& element_paths = {},
                 const std::string& map_key = "") const;
  // A tf2_msgs/TFMessage reader. Element layout: time (sec, nsec), frame_id, child_frame_id,
  // translation, rotation.
  Status CompileTf(Source* s) const;
  // Time order per topic: strictly increasing (head, ego) or non-decreasing (objects).
  Status CheckTime(Source* s, double t, bool strictly) const;

  // Adds a source and its handler (in the order of the roles: head, ego, objects).
  void Add(std::unique_ptr<Source> s, Handler h);
  bool HasRole(const std::string& role) const;
  const std::vector<std::unique_ptr<Source>>& all() const { return sources_; }

  // Reads every message of the added topics, in the recording's order, into its handler;
  // `progress` (if set) now and then with (messages read, messages of these topics). A topic
  // that plays two roles is an error naming `map_path`. Returns the messages read.
  Result<uint64_t> ReadAll(const std::string& map_path,
                           const std::function<void(size_t, size_t)>& progress);

 private:
  recording::Recording& rec_;
  std::vector<std::unique_ptr<Source>> sources_;
  std::vector<Handler> handlers_;
};

// The transforms of a tf2_msgs/TFMessage read by a CompileTf reader, into `buffer` (frames
// without their leading '/'; transforms with a non-finite or zero part are skipped), calling
// `on_edge(child, t)` after storing each (t: its header stamp, else the message's log time).
void ReadTfMessage(const Source& s, const recording::RawMessage& m, TransformBuffer* buffer,
                   const std::function<void(const std::string& child, double t)>& on_edge = {});

}  // namespace heed::ingest::internal
