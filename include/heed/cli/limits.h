// Command-line flags for the limits against hostile input (docs/format.md, "Limits on hostile
// input"): each flag fills a field of the reader's options struct, whose default is the flag's.
// Used by the CLI commands only.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "heed/recording/bag.h"
#include "heed/recording/mcap.h"
#include "heed/recording/message.h"

namespace heed::cli {

// The limits of the commands that read recordings (inspect, ingest, analyze, monitor).
struct RecordingLimits {
  recording::McapReaderOptions mcap;
  recording::BagReaderOptions bag;
  recording::DecodeOptions decode;
};

// Adds to `cmd`, with the structs' defaults shown in --help:
//   --max-chunk-mib N         McapReaderOptions::max_held_chunk_bytes (MCAP chunk bytes held at
//                             once, 1024)
//   --max-record-mib N        max_record_bytes of the MCAP and bag readers (largest record, 1024)
//   --max-message-elements N  DecodeOptions::max_elements (decoded elements per message, 4194304)
// The values land in *limits while the command line is parsed; out of range is a command-line
// error (exit 2).
void AddRecordingLimitFlags(CLI::App* cmd, RecordingLimits* limits);

// Adds --allowed-host NAME (repeatable) to `cmd`: Host headers the dashboard accepts besides
// IP literals, its own host and localhost (DashboardOptions::allowed_hosts; default none).
void AddAllowedHostFlag(CLI::App* cmd, std::vector<std::string>* allowed_hosts);

}  // namespace heed::cli
