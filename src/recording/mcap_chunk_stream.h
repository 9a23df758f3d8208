// The records of one MCAP block — a chunk, decompressed (none / lz4 / zstd) as they are read, or
// a run of records outside chunks — read from the file in order through a bounded window, with
// every byte held counted against a budget shared by the whole process
// (McapReaderOptions::max_held_chunk_bytes). Private to src/recording (mcap.cc).
//
// Memory: in window mode a stream holds the record being read and what was decompressed ahead
// of it (≤ kWindowBytes unless one record is larger), plus a compressed input buffer
// (≤ kInputBytes) and the decompressor's own buffers; in keep mode (a chunk held whole, for
// the random access a chunk whose messages are out of time order needs) it holds every record.
// Buffers grow with the bytes the data really yields, never to a declared size before the data
// proves it; a record larger than the budget is refused when its header is read.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "heed/core/status.h"

namespace heed::recording::mcap_stream {

inline constexpr uint64_t kWindowBytes = 8ull << 20;  // decompressed ahead, window mode
inline constexpr uint64_t kInputBytes = 4ull << 20;   // compressed bytes read at once

// Bytes counted against the process-wide budget on held chunk bytes.
class Held {
 public:
  Held() = default;
  ~Held() { Set(0, UINT64_MAX); }
  Held(const Held&) = delete;
  Held& operator=(const Held&) = delete;
  // This holder to `n` bytes; false (nothing changed) when the process total would pass
  // `budget`. Shrinking always succeeds.
  bool Set(uint64_t n, uint64_t budget);
  uint64_t bytes() const { return bytes_; }
  static uint64_t Total();  // every holder of the process

 private:
  uint64_t bytes_ = 0;
};

struct StreamOptions {
  uint64_t max_record_bytes = 1ull << 30;
  uint64_t budget = 1ull << 30;  // max_held_chunk_bytes
  bool check_crc = true;
};

// What a stream reads: a Chunk record at [offset, offset + length) of the file (`chunk`), or
// the records [offset, offset + length) of a run outside chunks.
struct Source {
  int fd = -1;
  const std::string* path = nullptr;
  uint64_t file_size = 0;
  uint64_t offset = 0, length = 0;
  bool chunk = true;
};

struct Record {
  uint8_t op = 0;
  // Valid until the next Next(). In keep mode, once the stream has ended, data() + pos + 9 is
  // the content until the next Open or Shrink.
  const uint8_t* content = nullptr;
  uint64_t length = 0;               // of the content
  uint64_t pos = 0;                  // of the record (its opcode) within the block's records
};

class ChunkStream {
 public:
  ChunkStream();
  ~ChunkStream();
  ChunkStream(const ChunkStream&) = delete;
  ChunkStream& operator=(const ChunkStream&) = delete;

  // Reads the chunk's header (a run has none). `keep`: every record stays in one buffer
  // (data() + Record::pos). `raw_crc`: updated with every byte of the block's record, in
  // file order, once the stream has ended (the data section's CRC).
  Status Open(const Source& s, const StreamOptions& o, bool keep, uint32_t* raw_crc = nullptr);
  // The next record; *done at the end, after the end checks (the size the chunk declares,
  // the frame's end, the CRC of the decompressed records).
  Status Next(Record* r, bool* done);

  // The records from their start (keep mode).
  const uint8_t* data() const { return buf_.get(); }
  // The uncompressed size the chunk declares (a run: its length); its compression ("" none).
  uint64_t declared() const { return declared_; }
  const std::string& compression() const { return compression_; }
  int64_t start_ns() const { return start_ns_; }
  int64_t end_ns() const { return end_ns_; }
  // "chunk at byte N" or "" (a run), for messages.
  std::string Where() const;
  // An error at the chunk ("PATH: byte N: chunk at byte N (zstd): what"), or, in a run, at
  // byte `pos` of its records.
  Status Err(const std::string& what, uint64_t pos = 0) const;
  // Buffers over `keep_bytes` are freed (between blocks); held() follows.
  void Shrink(uint64_t keep_bytes);
  uint64_t held() const { return held_.bytes(); }
  // The last error was the budget's (a stream could read the chunk where keep mode cannot).
  bool over_budget() const { return over_budget_; }

 private:
  Status ReadFile(uint64_t offset, uint64_t n, uint8_t* dst) const;
  // Makes [begin_, begin_ + need) available (or fewer bytes at the end of the records).
  Status Fill(uint64_t need);
  // Grows the buffer to at least `need` bytes (`want` when the budget allows).
  Status Grow(uint64_t need, uint64_t want);
  // Decompresses (or reads) into [end_, cap_) up to the declared size.
  Status Produce();
  Status ProduceZstd(uint8_t* dst, uint64_t room, uint64_t* made);
  Status ProduceLz4(uint8_t* dst, uint64_t room, uint64_t* made);
  Status RefillInput();
  // What a buffer may take beyond its need: an eighth of the budget the process has left.
  uint64_t Share() const;
  Status Charge();
  Status Finish();
  Status BudgetError(const std::string& what, uint64_t bytes) const;

  Source src_;
  StreamOptions opt_;
  bool keep_ = false;
  uint32_t* raw_crc_ = nullptr;
  std::string compression_;
  int64_t start_ns_ = 0, end_ns_ = 0;
  uint64_t declared_ = 0;
  uint32_t want_crc_ = 0, crc_ = 0;
  uint64_t records_at_ = 0;   // file offset of the (compressed) records
  uint64_t records_len_ = 0;  // their length in the file
  uint64_t read_ = 0;         // compressed bytes read so far
  // The window: buf_[0] is byte base_ of the records; [begin_, end_) not yet returned.
  struct Free {
    void operator()(uint8_t* p) const;
  };
  std::unique_ptr<uint8_t, Free> buf_;
  uint64_t cap_ = 0, begin_ = 0, end_ = 0, base_ = 0;
  uint64_t produced_ = 0;  // decompressed bytes so far
  bool ended_ = false;     // the decompressor has nothing more to give
  std::vector<uint8_t> in_;
  uint64_t in_pos_ = 0, in_len_ = 0;
  struct Codec;
  std::unique_ptr<Codec> codec_;
  uint64_t codec_bytes_ = 0;  // the decompressor's buffers, as charged
  Held held_;
  bool done_ = false;
  mutable bool over_budget_ = false;
};

}  // namespace heed::recording::mcap_stream
