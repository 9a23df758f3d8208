// A drive written as a recording (for `heed simulate --format bag|mcap` and the tests): head pose
// as geometry_msgs/PoseStamped, odometry as nav_msgs/Odometry and the objects as the custom
// heed_msgs/TrackedObjectArray (its definition carried in the file), with the topic map that
// reads them back (docs/method.md M10).
#pragma once

#include <string>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::ingest {

enum class RecordingFormat { kBag, kMcap };

struct DriveRecordingTopics {
  std::string head = "/driver/head_pose";
  std::string ego = "/odom";
  std::string objects = "/perception/tracks";
};

struct DriveRecordingOptions {
  RecordingFormat format = RecordingFormat::kBag;
  DriveRecordingTopics topics;
  // geometry_msgs/PoseStamped has no confidence: a sample below this confidence (the head
  // conditioning's default minimum, M3) is written without an orientation (all NaN), which
  // step 1 of M3 drops exactly as it drops the low-confidence row.
  double min_confidence = 0.5;
  std::string Validate() const;
};

struct DriveRecordingSummary {
  uint64_t messages = 0;
  uint64_t bytes = 0;
};

// Writes `drive` (head, ego, objects) to `path`, all or nothing. The drive's keys (meta) are not
// in the recording: they go beside it as STEM.yaml (`heed simulate` copies the folder's
// drive.yaml there), where ReadRecordingMeta (to_drive.h) reads them.
Result<DriveRecordingSummary> WriteDriveRecording(const Drive& drive, const std::string& path,
                                                  const DriveRecordingOptions& options = {});

// The topic map YAML that reads such recordings.
std::string DriveRecordingTopicMap(const DriveRecordingTopics& topics = {});

}  // namespace heed::ingest
