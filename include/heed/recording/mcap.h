// MCAP (https://mcap.dev/spec): records, chunks (none / lz4 / zstd, CRCs checked), the summary
// and its indexes when present and a scan when not; rosbag2 folders (metadata.yaml + split
// files in time order) and folders of .mcap files. Only ros2msg schemas with cdr messages are
// decodable; rosbag2 service-event channels are skipped.
#pragma once

#include <memory>
#include <string>

#include "heed/recording/recording.h"

namespace heed::recording {

struct McapReaderOptions {
  uint64_t max_record_bytes = 1ull << 30;  // larger length fields are errors, not allocations
  bool check_crc = true;
  std::string Validate() const;
};

// A single .mcap file, a rosbag2 folder or a folder of .mcap files.
Result<std::unique_ptr<Recording>> OpenMcap(const std::string& path,
                                            const McapReaderOptions& options = {});

}  // namespace heed::recording
