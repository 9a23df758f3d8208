// MCAP writer (https://mcap.dev/spec) for ROS 2 recordings: ros2msg schemas, cdr channels,
// chunks (none / lz4 / zstd) with message indexes, and a summary (schemas, channels,
// statistics, chunk indexes, summary offsets) — or, on request, no summary. Used by
// `heed simulate` to write studies as .mcap and by the reader's tests. The file is written to
// a hidden temporary name beside `path` and renamed into place by Close(): an unclosed or
// failed writer leaves nothing behind.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "heed/core/status.h"

namespace heed::recording {

struct McapWriterOptions {
  bool chunked = true;                    // false: messages as top-level records
  std::string compression = "zstd";       // chunks: "" (none), "lz4" or "zstd"
  uint64_t chunk_bytes = 1ull << 20;      // a chunk is closed once its records reach this
  int zstd_level = 3;
  bool summary = true;  // false: DataEnd + a footer with summary_start 0 (readers must scan)
  std::string profile = "ros2";
  std::string library = "heed";
  std::string Validate() const;
};

struct McapWriteSummary {
  uint64_t messages = 0;
  uint64_t chunks = 0;
  uint64_t bytes = 0;  // of the file
};

class McapWriter {
 public:
  static Result<std::unique_ptr<McapWriter>> Create(const std::string& path,
                                                    const McapWriterOptions& options = {});
  ~McapWriter();  // removes the temporary file unless Close() succeeded
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // A ros2msg schema: `name` "pkg/msg/Type", `definition` the .msg text with its dependencies
  // ("=====" + "MSG: pkg/msg/Type" sections). Returns the schema id.
  Result<uint16_t> AddSchema(const std::string& name, const std::string& definition);
  // A cdr channel on `topic` with the given schema. Returns the channel id.
  Result<uint16_t> AddChannel(const std::string& topic, uint16_t schema_id);
  // One message (CDR bytes, encapsulation header included). Log times need not be ordered.
  Status Write(uint16_t channel_id, int64_t log_time_ns, std::span<const uint8_t> data,
               int64_t publish_time_ns = -1);  // -1: the log time
  Result<McapWriteSummary> Close();

 private:
  struct Impl;
  explicit McapWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace heed::recording
