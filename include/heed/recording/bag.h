// ROS 1 bag format 2.0 (http://wiki.ros.org/Bags/Format/2.0): bag header, connections, chunks
// (none / bz2 / lz4), index records; a bag without its index (cut short, never closed) is read
// by scanning its records, with a warning.
#pragma once

#include <memory>
#include <string>

#include "heed/recording/recording.h"

namespace heed::recording {

struct BagReaderOptions {
  // Largest record (header or data) accepted; a length field beyond it is an error, never an
  // allocation (hostile files).
  uint64_t max_record_bytes = 1ull << 30;
  std::string Validate() const;
};

Result<std::unique_ptr<Recording>> OpenRosBag(const std::string& path,
                                              const BagReaderOptions& options = {});

}  // namespace heed::recording
