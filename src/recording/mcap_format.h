// MCAP wire constants (https://mcap.dev/spec) shared by the reader (mcap.cc) and the writer
// (mcap_writer.cc). Private to src/recording.
#pragma once

#include <zlib.h>

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include <fmt/format.h>

namespace heed::recording::mcap_format {

static_assert(std::endian::native == std::endian::little, "MCAP is little endian");

inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

inline constexpr uint64_t kRecordHeaderBytes = 1 + 8;          // opcode, content length
inline constexpr uint64_t kFooterContentBytes = 8 + 8 + 4;     // summary_start, offset, crc
inline constexpr uint64_t kFooterRecordBytes = kRecordHeaderBytes + kFooterContentBytes;
inline constexpr uint64_t kMessagePrefixBytes = 2 + 4 + 8 + 8;  // channel, seq, log, publish

// CRC-32 (ISO-HDLC, as zlib): `crc` is the running value (0 to start).
inline uint32_t Crc32(uint32_t crc, const uint8_t* data, size_t n) {
  while (n > 0) {
    const size_t step = n > (1u << 30) ? (1u << 30) : n;
    crc = static_cast<uint32_t>(::crc32(crc, data, static_cast<uInt>(step)));
    data += step;
    n -= step;
  }
  return crc;
}

// "Message", or "opcode 0x41" for an opcode the spec does not define.
inline std::string OpName(uint8_t op) {
  static const char* kNames[] = {"",        "Header",     "Footer",   "Schema",   "Channel",
                                 "Message", "Chunk",      "MessageIndex", "ChunkIndex",
                                 "Attachment", "AttachmentIndex", "Statistics", "Metadata",
                                 "MetadataIndex", "SummaryOffset", "DataEnd"};
  return op >= 1 && op <= 0x0F ? kNames[op] : fmt::format("opcode 0x{:02x}", op);
}

inline uint16_t LoadU16(const uint8_t* p) {
  uint16_t v;
  std::memcpy(&v, p, 2);
  return v;
}
inline uint32_t LoadU32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
inline uint64_t LoadU64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

}  // namespace heed::recording::mcap_format
