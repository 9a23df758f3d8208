// The CLI's side of recordings (METHOD.md M10): heed inspect, heed ingest and the recording
// drives of heed analyze / heed report (internal to the CLI).
#pragma once

#include <string>

#include "heed/core/status.h"
#include "heed/ingest/to_drive.h"
#include "heed/ingest/topic_map.h"

namespace heed::cli {

// Reads a recording's drive with progress on stderr (unless quiet). `need_all_roles`: the map
// must name head, ego and objects (analysis), else only the roles it names (ingest).
Result<ingest::RecordingDrive> ReadRecordingForAnalysis(const std::string& path,
                                                           const ingest::TopicMap& map,
                                                           bool need_all_roles, bool quiet);

// When the map has head.images: loads the vision plugin's head-pose stage (cli.cc).
Status InstallImageHeadIfNeeded(const ingest::TopicMap& map);
Status LoadImageHeadPlugin();

}  // namespace heed::cli
