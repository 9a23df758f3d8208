// Writes ROS 1 bag v2.0 files (http://wiki.ros.org/Bags/Format/2.0) that rosbag (python3-rosbag,
// `rosbag info`) and OpenRosBag read: connections with their message definitions, chunks
// (uncompressed or lz4), one index data record per connection after each chunk, and the index
// (connection and chunk info records) at the end. The file is written under a temporary name
// beside `path` and renamed into place by Close(): nothing half-written is left at `path`.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "heed/core/status.h"

namespace heed::recording {

struct BagWriterOptions {
  std::string compression = "none";   // "none" or "lz4"
  uint64_t chunk_bytes = 768 * 1024;  // a chunk is closed once its records reach this size
  std::string Validate() const;
};

struct BagConnection {
  std::string topic;               // "/odom"
  std::string type;                // "nav_msgs/Odometry"
  std::string md5sum;              // the type's ROS MD5 ("*" when unknown)
  std::string message_definition;  // full text, nested types after "=====" lines
  std::string callerid;            // optional: the publishing node
  bool latching = false;
};

struct BagWriteSummary {
  uint64_t messages = 0;
  uint32_t connections = 0;
  uint32_t chunks = 0;
  uint64_t bytes = 0;  // file size
};

class BagWriter {
 public:
  static Result<std::unique_ptr<BagWriter>> Create(const std::string& path,
                                                   const BagWriterOptions& options = {});
  ~BagWriter();  // without Close(): the temporary file is removed, `path` is untouched
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  // Returns the connection id to pass to Write().
  Result<uint32_t> AddConnection(const BagConnection& connection);
  // log_time_ns: the record time, >= 0 and below 2^32 s.
  Status Write(uint32_t connection, int64_t log_time_ns, std::span<const uint8_t> data);
  // Writes the last chunk and the index, then renames the file into place.
  Result<BagWriteSummary> Close();

 private:
  BagWriter(std::string path, std::string tmp_path, std::FILE* f, BagWriterOptions options);
  Status FlushChunk();
  Status Put(const std::string& bytes);

  struct ChunkInfo {
    uint64_t pos = 0;
    int64_t start_ns = 0, end_ns = 0;
    std::map<uint32_t, uint32_t> counts;
  };
  std::string path_, tmp_path_;
  std::FILE* f_ = nullptr;
  BagWriterOptions options_;
  uint64_t pos_ = 0;  // bytes written
  std::vector<BagConnection> connections_;
  std::vector<bool> written_;         // the connection record is in a chunk already
  std::string chunk_;                 // the current chunk's records, uncompressed
  std::map<uint32_t, std::vector<std::pair<int64_t, uint32_t>>> chunk_index_;  // time, offset
  ChunkInfo current_;
  std::vector<ChunkInfo> chunks_;
  uint64_t messages_ = 0;
  bool closed_ = false;
};

}  // namespace heed::recording
