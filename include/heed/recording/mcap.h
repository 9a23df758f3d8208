// MCAP (https://mcap.dev/spec): records, chunks (none / lz4 / zstd, CRCs checked), the summary
// and its indexes when present and a scan when not; rosbag2 folders (metadata.yaml + split
// files in time order) and folders of .mcap files. Schemas are found wherever the file puts
// them (summary, data section, chunks). rosbag2 service-event channels are skipped.
//
// Message encodings (TopicInfo::encoding, message/schema):
// - cdr/ros2msg: ROS 2 messages, decoded by message.h as they are.
// - json/jsonschema and json schemaless: each message is rewritten as CDR under a ros2msg
//   definition heed synthesizes — from the JSON Schema (object -> nested type, number ->
//   float64, integer -> int64, boolean -> bool, string -> string, string with contentEncoding
//   base64 -> uint8[], array -> a sequence of its items' type; properties in schema order),
//   or, schemaless, from the channel's messages in its first block (numbers as float64). An
//   object of exactly {sec, nanosec} integers is a builtin_interfaces/Time and one of exactly
//   {stamp, frame_id} a std_msgs/Header, as in ROS 2. A missing or null number reads as NaN
//   (integers as 0), a missing string as "", a missing array as empty.
// - protobuf/protobuf: the schema is a serialized google.protobuf.FileDescriptorSet; messages
//   are parsed with libprotobuf (DescriptorPool + DynamicMessageFactory) and rewritten as CDR
//   under the definition of the descriptor (double -> float64, float -> float32, [s|u]int32 /
//   [s]fixed32 / enums -> int32 / uint32, 64-bit likewise, bytes -> uint8[], repeated ->
//   sequence, maps -> sequences of {key, value}); type "a.b.Outer.Inner" is "a_b/Outer_Inner"
//   (so package geometry_msgs, message PoseStamped is geometry_msgs/PoseStamped).
// Other encodings (ros1 in MCAP included) are listed with TopicInfo::undecodable set.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "heed/recording/recording.h"

namespace heed::recording {

struct McapReaderOptions {
  uint64_t max_record_bytes = 1ull << 30;  // larger length fields are errors, not allocations
  bool check_crc = true;
  // Budget on the bytes held for chunks at once (decompressed records, compressed input,
  // decompressor buffers, message index), shared by every MCAP reader of the process. Chunks
  // whose messages are in log-time order are streamed through a window of ≤ 8 MiB (plus the
  // largest record), so chunks overlapping in time cost a window each, not their size; a chunk
  // whose messages are out of order is held whole. Buffers grow with the bytes the data yields,
  // never to a declared size first. When one more byte would pass the budget, opening or
  // Read() fails with one line naming the file, the chunk and this option (exit 2 at the CLI;
  // `--max-chunk-mib` raises it). Default 1 GiB.
  uint64_t max_held_chunk_bytes = 1ull << 30;
  // true: every channel's messages as stored (json / protobuf not rewritten, no topic
  // refused for its encoding): for framing checks such as the conformance suite.
  bool raw_messages = false;
  std::string Validate() const;
};

// A single .mcap file, a rosbag2 folder or a folder of .mcap files.
Result<std::unique_ptr<Recording>> OpenMcap(const std::string& path,
                                            const McapReaderOptions& options = {});

// The attachments and metadata records of one MCAP file (`heed inspect` lists them), from the
// summary's indexes when its statistics say they are complete, else by a scan of the data
// section's records (chunks skipped, not decompressed).
struct McapAttachment {
  std::string name, media_type;
  int64_t log_time_ns = 0, create_time_ns = 0;
  uint64_t data_bytes = 0;
  std::vector<uint8_t> data;  // only when read `with_data`
};
struct McapMetadata {
  std::string name;
  std::vector<std::pair<std::string, std::string>> entries;  // in file order
};
struct McapExtras {
  std::vector<McapAttachment> attachments;
  std::vector<McapMetadata> metadata;
};
Result<McapExtras> ReadMcapExtras(const std::string& file, const McapReaderOptions& options = {},
                                  bool with_data = false);

}  // namespace heed::recording
