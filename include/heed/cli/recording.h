// The CLI's side of recordings (docs/method.md M10): the image head-pose stage the pipeline leaves
// to its caller (internal to the CLI).
#pragma once

#include <string>

#include "heed/core/status.h"
#include "heed/ingest/topic_map.h"

namespace heed::cli {

// When the map has head.images: loads the vision plugin's head-pose stage (cli.cc).
Status InstallImageHeadIfNeeded(const ingest::TopicMap& map);
Status LoadImageHeadPlugin();

}  // namespace heed::cli
