// Recording -> Drive (docs/method.md M10): the topics a topic map names, read with compiled field
// readers, into the same in-memory drive a drive folder gives (core/drive.h).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/recording/bag.h"
#include "heed/recording/mcap.h"
#include "heed/recording/message.h"
#include "heed/recording/recording.h"
#include "heed/ingest/topic_map.h"
#include "heed/tracking/config.h"

namespace heed::ingest {

struct ToDriveOptions {
  // Objects with `tracked: false` go through `heed track`'s filters with these parameters.
  tracking::TrackerConfig tracker = tracking::TrackerConfig::Defaults();
  // Called now and then with (messages read, messages of the mapped topics).
  std::function<void(size_t, size_t)> progress;
  // The container readers' limits against hostile input (docs/format.md, "Limits on hostile
  // input"; --max-chunk-mib, --max-record-mib).
  recording::McapReaderOptions mcap;
  recording::BagReaderOptions bag;
  std::string Validate() const;
};

struct RecordingDrive {
  Drive drive;  // drive.source = the recording's path
  bool has_head = false, has_ego = false, has_objects = false;  // the roles the map names
  size_t messages = 0;                                          // messages read
  std::vector<std::string> warnings;  // the recording's own warnings, prefixed with its path
};

// The drive keys of a recording (M10): STEM.yaml beside a recording file or drive.yaml inside
// a rosbag2 folder, each key it leaves out taken from the topic map's defaults; the drive name
// defaults to the stem (file name without extension, or the folder name).
Result<DriveMeta> ReadRecordingMeta(const std::string& path, const DriveDefaults& defaults);

// Reads the roles of `map` from an open recording. A role whose topic is missing, a path that
// does not resolve or a type that cannot play the role: one error naming the recording, topic
// and field. Head and ego times strictly increasing, object times non-decreasing (as M2),
// errors naming the topic and the message index.
Result<RecordingDrive> ToDrive(recording::Recording& recording, const TopicMap& map,
                               const ToDriveOptions& options = {});
// Opens `path`, reads its keys and its roles.
Result<RecordingDrive> ReadRecordingDrive(const std::string& path, const TopicMap& map,
                                          const ToDriveOptions& options = {});

// The drive folder (M2) of the roles a recording names, every number written so that reading it
// back gives the same doubles (so analysing the folder equals analysing the recording). Files
// as {name, content}, for io::StagedDir.
std::vector<std::pair<std::string, std::string>> DriveFolderFiles(const RecordingDrive& d);

}  // namespace heed::ingest
