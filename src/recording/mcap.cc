// MCAP reader (https://mcap.dev/spec), see mcap.h.
//
// A file is cut into blocks, the units read at once: its chunks (from the summary's chunk
// indexes, or found by a scan) and runs of messages outside chunks (≤ kRunBytes each, found by
// a scan). Read() merges the blocks of every file of the recording by log time: blocks are
// taken in the order of their first log time and a block is loaded only once the earliest
// pending message is not earlier than its first log time, so only blocks whose time ranges
// overlap are held at once. Memory: the decompressed size of the chunks overlapping in time
// (one chunk for a file written in time order) plus one compressed chunk buffer.
#include "heed/recording/mcap.h"

#include <fcntl.h>
#include <lz4frame.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <queue>
#include <set>
#include <string_view>
#include <system_error>
#include <unordered_map>

#include <fmt/format.h>

#include "src/recording/mcap_format.h"
#include "src/recording/transcode.h"

namespace heed::recording {

std::string McapReaderOptions::Validate() const {
  if (max_record_bytes < 1024) return "max_record_bytes must be at least 1024";
  if (max_record_bytes > (1ull << 40)) return "max_record_bytes must be at most 2^40";
  if (max_held_chunk_bytes < (1ull << 20)) return "max_held_chunk_bytes must be at least 1 MiB";
  return "";
}

namespace {

namespace mf = mcap_format;
namespace fs = std::filesystem;

constexpr uint64_t kRunBytes = 4ull << 20;  // messages outside chunks: read in runs of ≤ this

// Bytes held for chunks by every reader of the process (McapReaderOptions::max_held_chunk_bytes).
std::atomic<uint64_t> g_held_chunk_bytes{0};

std::string BudgetError(uint64_t budget, uint64_t held) {
  return fmt::format("the chunks held at once (overlapping in time) would pass "
                     "max_held_chunk_bytes {} ({} bytes held already)",
                     budget, held);
}

// Bounded little-endian reader over one record's content; any read past the end sets bad().
class Cursor {
 public:
  Cursor(const uint8_t* p, uint64_t n) : p_(p), n_(n) {}
  uint8_t U8() { return Take(1) ? p_[pos_ - 1] : 0; }
  uint16_t U16() { return Take(2) ? mf::LoadU16(p_ + pos_ - 2) : 0; }
  uint32_t U32() { return Take(4) ? mf::LoadU32(p_ + pos_ - 4) : 0; }
  uint64_t U64() { return Take(8) ? mf::LoadU64(p_ + pos_ - 8) : 0; }
  std::string_view Str() {
    const uint32_t len = U32();
    if (!Take(len)) return {};
    return {reinterpret_cast<const char*>(p_ + pos_ - len), len};
  }
  // A uint32 byte-length-prefixed region (maps, arrays) or a uint64 one.
  Cursor Sub32() { return SubOf(U32()); }
  Cursor Sub64() { return SubOf(U64()); }
  const uint8_t* here() const { return p_ + pos_; }
  uint64_t pos() const { return pos_; }
  uint64_t left() const { return n_ - pos_; }
  bool bad() const { return bad_; }
  bool done() const { return pos_ >= n_; }

 private:
  bool Take(uint64_t k) {
    if (bad_ || k > n_ - pos_) {
      bad_ = true;
      return false;
    }
    pos_ += k;
    return true;
  }
  Cursor SubOf(uint64_t len) {
    const uint64_t at = pos_;
    if (!Take(len)) return Cursor(p_, 0).Bad();
    return Cursor(p_ + at, len);
  }
  Cursor Bad() {
    bad_ = true;
    return *this;
  }
  const uint8_t* p_;
  uint64_t n_;
  uint64_t pos_ = 0;
  bool bad_ = false;
};

// "Message", or "opcode 0x41" for an opcode the spec does not define.
std::string OpName(uint8_t op) {
  static const char* kNames[] = {"",        "Header",     "Footer",   "Schema",   "Channel",
                                 "Message", "Chunk",      "MessageIndex", "ChunkIndex",
                                 "Attachment", "AttachmentIndex", "Statistics", "Metadata",
                                 "MetadataIndex", "SummaryOffset", "DataEnd"};
  return op >= 1 && op <= 0x0F ? kNames[op] : fmt::format("opcode 0x{:02x}", op);
}

struct SchemaRec {
  std::string name, encoding, data;
};
struct ChannelRec {
  uint16_t schema_id = 0;
  std::string topic, message_encoding;
};
struct ChannelStat {
  uint64_t count = 0;
  int64_t first = 0, last = 0;
  void Add(int64_t t) {
    if (count == 0 || t < first) first = t;
    if (count == 0 || t > last) last = t;
    ++count;
  }
};

// A chunk or a run of messages outside chunks.
struct Block {
  uint32_t file = 0;
  bool chunk = true;
  uint64_t offset = 0;  // chunk: start of the Chunk record; run: start of its first record
  uint64_t length = 0;  // chunk: the whole record (header included); run: bytes of the run
  int64_t start_ns = 0, end_ns = 0;
  std::vector<uint16_t> channels;  // channels with messages in the block (when known)
  bool channels_known = false;
  uint32_t seq = 0;  // rank in file order (ties in log time go by it)
};

struct ChunkHeader {
  int64_t start_ns = 0, end_ns = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  const uint8_t* records = nullptr;
  uint64_t records_size = 0;
};

std::string Hex32(uint32_t v) { return fmt::format("0x{:08x}", v); }

class File {
 public:
  File(std::string path, const McapReaderOptions& options) : path_(std::move(path)), opt_(options) {}
  ~File() {
    if (fd_ >= 0) ::close(fd_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  Status Open(uint32_t index, std::vector<Block>* blocks);
  // Opens the file, checks the magic and finds the footer (none when the file is not closed).
  Status OpenFd(std::optional<uint64_t>* footer_at, uint64_t* summary_start,
                uint32_t* summary_crc);
  // The attachments and metadata (mcap.h ReadMcapExtras), after OpenFd.
  Status ReadExtras(std::optional<uint64_t> footer_at, uint64_t summary_start, bool with_data,
                    McapExtras* out);
  // The scan's buffers are not needed once the file is open.
  void FreeScanBuffers();
  // `limit`: the most bytes the decompressed records may take (the budget left).
  Status Load(const Block& b, std::vector<uint8_t>* raw, std::vector<uint8_t>* out,
              const uint8_t** records, uint64_t* records_size, uint64_t limit);

  const std::string& path() const { return path_; }
  const std::map<uint16_t, SchemaRec>& schemas() const { return schemas_; }
  const std::map<uint16_t, ChannelRec>& channels() const { return channels_; }
  const std::map<uint16_t, ChannelStat>& stats() const { return stats_; }
  const std::map<uint16_t, uint64_t>& stat_counts() const { return stat_counts_; }
  bool has_stat_counts() const { return has_stat_counts_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

  Status Err(uint64_t offset, const std::string& what) const {
    return InvalidInput(fmt::format("{}: byte {}: {}", path_, offset, what));
  }

 private:
  Status ReadAt(uint64_t offset, uint64_t n, std::vector<uint8_t>* buf) const;
  // Bytes [offset, offset+n) through a read-ahead window (sequential scans).
  Result<const uint8_t*> Window(uint64_t offset, uint64_t n);
  Status ReadSummary(uint64_t summary_start, uint64_t footer_at, uint32_t summary_crc,
                     bool* indexed, std::vector<Block>* blocks);
  Status ReadMessageIndexes(uint64_t chunk_end, uint64_t length);
  Status Scan(uint64_t end, bool closed, uint32_t index, std::vector<Block>* blocks);
  // Records of a decompressed chunk or a run: schemas and channels are taken, messages counted.
  Status TakeRecords(const uint8_t* p, uint64_t n, const std::string& where, Block* b,
                     uint64_t* messages);
  // Only the Schema records of a decompressed chunk.
  Status TakeSchemas(const uint8_t* p, uint64_t n, uint64_t at);
  Status AddSchema(Cursor c, uint64_t at);
  Status AddChannel(Cursor c, uint64_t at);
  Result<ChunkHeader> ParseChunk(const uint8_t* content, uint64_t n, uint64_t at) const;
  // Into *out, which grows with the bytes the data yields up to `limit`.
  Status Decompress(const ChunkHeader& h, uint64_t at, std::vector<uint8_t>* out,
                    uint64_t limit) const;

  std::string path_;
  McapReaderOptions opt_;
  int fd_ = -1;
  uint64_t size_ = 0;
  std::map<uint16_t, SchemaRec> schemas_;
  std::map<uint16_t, ChannelRec> channels_;
  std::map<uint16_t, ChannelStat> stats_;
  std::map<uint16_t, uint64_t> stat_counts_;  // Statistics.channel_message_counts
  bool has_stat_counts_ = false;
  std::vector<std::string> warnings_;
  std::vector<uint8_t> window_, chunk_raw_, chunk_out_;  // scan buffers
  uint64_t window_at_ = 0, window_len_ = 0;
};

Status File::ReadAt(uint64_t offset, uint64_t n, std::vector<uint8_t>* buf) const {
  if (offset > size_ || n > size_ - offset) {
    return Err(offset, fmt::format("{} bytes needed, the file ends at byte {}", n, size_));
  }
  if (buf->size() < n) buf->resize(n);
  uint64_t done = 0;
  while (done < n) {
    const ssize_t r = ::pread(fd_, buf->data() + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0) {
      if (errno == EINTR) continue;
      return IoError(fmt::format("{}: byte {}: read failed: {}", path_, offset + done,
                                 std::strerror(errno)));
    }
    if (r == 0) return Err(offset + done, "unexpected end of file (file changed while read?)");
    done += static_cast<uint64_t>(r);
  }
  return Status::Ok();
}

Result<const uint8_t*> File::Window(uint64_t offset, uint64_t n) {
  if (offset >= window_at_ && offset + n <= window_at_ + window_len_) {
    return window_.data() + (offset - window_at_);
  }
  const uint64_t want = std::min(std::max(n, kRunBytes), size_ - offset);
  window_len_ = 0;
  HEED_RETURN_IF_ERROR(ReadAt(offset, want, &window_));
  window_at_ = offset;
  window_len_ = want;
  return window_.data();
}

Status File::OpenFd(std::optional<uint64_t>* footer_at, uint64_t* summary_start,
                    uint32_t* summary_crc) {
  fd_ = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) return IoError(fmt::format("{}: cannot open: {}", path_, std::strerror(errno)));
  struct stat st;
  if (::fstat(fd_, &st) != 0) {
    return IoError(fmt::format("{}: cannot stat: {}", path_, std::strerror(errno)));
  }
  size_ = static_cast<uint64_t>(st.st_size);
  if (size_ == 0) return InvalidInput(path_ + ": empty file (not an MCAP recording)");
  std::vector<uint8_t> head;
  if (size_ < sizeof(mf::kMagic)) {
    return Err(size_, "file ends inside the 8-byte MCAP magic (truncated or not MCAP)");
  }
  HEED_RETURN_IF_ERROR(ReadAt(0, sizeof(mf::kMagic), &head));
  if (std::memcmp(head.data(), mf::kMagic, sizeof(mf::kMagic)) != 0) {
    return Err(0, "not an MCAP file (no \\x89MCAP0\\r\\n magic)");
  }
  // The footer and the closing magic, when the file was closed.
  *summary_start = 0;
  *summary_crc = 0;
  const uint64_t tail = mf::kFooterRecordBytes + sizeof(mf::kMagic);
  if (size_ >= sizeof(mf::kMagic) + tail) {
    std::vector<uint8_t> t;
    HEED_RETURN_IF_ERROR(ReadAt(size_ - tail, tail, &t));
    if (std::memcmp(t.data() + mf::kFooterRecordBytes, mf::kMagic, sizeof(mf::kMagic)) == 0 &&
        t[0] == mf::kFooter && mf::LoadU64(t.data() + 1) == mf::kFooterContentBytes) {
      *footer_at = size_ - tail;
      *summary_start = mf::LoadU64(t.data() + 9);
      *summary_crc = mf::LoadU32(t.data() + 25);
    }
  }
  if (*footer_at && *summary_start != 0 &&
      (*summary_start < sizeof(mf::kMagic) || *summary_start > **footer_at)) {
    return Err(**footer_at, fmt::format("footer's summary_start {} is outside the file "
                                        "(the footer is at byte {})",
                                        *summary_start, **footer_at));
  }
  return Status::Ok();
}

Status File::Open(uint32_t index, std::vector<Block>* blocks) {
  std::optional<uint64_t> footer_at;
  uint64_t summary_start = 0;
  uint32_t summary_crc = 0;
  HEED_RETURN_IF_ERROR(OpenFd(&footer_at, &summary_start, &summary_crc));
  if (footer_at && summary_start != 0) {
    if (summary_start < sizeof(mf::kMagic) || summary_start > *footer_at) {
      return Err(*footer_at, fmt::format("footer's summary_start {} is outside the file "
                                         "(the footer is at byte {})",
                                         summary_start, *footer_at));
    }
    bool indexed = false;
    std::vector<Block> mine;
    HEED_RETURN_IF_ERROR(ReadSummary(summary_start, *footer_at, summary_crc, &indexed, &mine));
    if (indexed) {
      for (Block& b : mine) b.file = index;
      blocks->insert(blocks->end(), mine.begin(), mine.end());
      return Status::Ok();
    }
    // A summary without chunk indexes (messages outside chunks, or channels only inside
    // chunks): the data section is scanned, which the summary bounds.
    stats_.clear();
    return Scan(summary_start, true, index, blocks);
  }
  if (!footer_at) {
    warnings_.push_back("no footer (file not closed or cut short): read by scanning");
  }
  return Scan(footer_at ? *footer_at : size_, footer_at.has_value(), index, blocks);
}

void File::FreeScanBuffers() {
  std::vector<uint8_t>().swap(window_);
  std::vector<uint8_t>().swap(chunk_raw_);
  std::vector<uint8_t>().swap(chunk_out_);
  window_at_ = window_len_ = 0;
}

Status File::AddSchema(Cursor c, uint64_t at) {
  const uint16_t id = c.U16();
  SchemaRec s;
  s.name = c.Str();
  s.encoding = c.Str();
  const uint32_t len = c.U32();
  if (c.bad() || len > c.left()) {
    return Err(at, fmt::format("Schema record: data length {} exceeds the record", len));
  }
  s.data.assign(reinterpret_cast<const char*>(c.here()), len);
  if (id == 0) return Err(at, "Schema record with id 0 (reserved)");
  schemas_.insert_or_assign(id, std::move(s));
  return Status::Ok();
}

Status File::AddChannel(Cursor c, uint64_t at) {
  const uint16_t id = c.U16();
  ChannelRec ch;
  ch.schema_id = c.U16();
  ch.topic = c.Str();
  ch.message_encoding = c.Str();
  c.Sub32();  // metadata
  if (c.bad()) return Err(at, "Channel record shorter than its fields");
  channels_.insert_or_assign(id, std::move(ch));
  return Status::Ok();
}

Status File::ReadSummary(uint64_t summary_start, uint64_t footer_at, uint32_t summary_crc,
                         bool* indexed, std::vector<Block>* blocks) {
  const uint64_t n = footer_at - summary_start;
  if (n > opt_.max_record_bytes) {
    return Err(summary_start, fmt::format("summary section of {} bytes exceeds max_record_bytes "
                                          "{}", n, opt_.max_record_bytes));
  }
  std::vector<uint8_t> buf;
  HEED_RETURN_IF_ERROR(ReadAt(summary_start, n + 1 + 8 + 16, &buf));  // + footer prefix
  if (opt_.check_crc && summary_crc != 0) {
    const uint32_t crc = mf::Crc32(0, buf.data(), n + 25);
    if (crc != summary_crc) {
      return Err(summary_start, fmt::format("summary CRC {} does not match the footer's {} "
                                            "(corrupt summary)", Hex32(crc), Hex32(summary_crc)));
    }
  }
  bool have_stats = false;
  uint64_t stat_messages = 0;
  std::vector<Block> chunks;
  std::set<uint16_t> indexed_channels;
  uint64_t pos = 0;
  while (pos < n) {
    const uint64_t at = summary_start + pos;
    if (n - pos < mf::kRecordHeaderBytes) return Err(at, "summary ends inside a record header");
    const uint8_t op = buf[pos];
    const uint64_t len = mf::LoadU64(buf.data() + pos + 1);
    if (len > n - pos - mf::kRecordHeaderBytes) {
      return Err(at, fmt::format("{} record of {} bytes runs past the summary's end", OpName(op),
                                 len));
    }
    Cursor c(buf.data() + pos + mf::kRecordHeaderBytes, len);
    if (op == mf::kSchema) {
      HEED_RETURN_IF_ERROR(AddSchema(c, at));
    } else if (op == mf::kChannel) {
      HEED_RETURN_IF_ERROR(AddChannel(c, at));
    } else if (op == mf::kStatistics) {
      stat_messages = c.U64();
      c.U16();  // schema_count
      for (int i = 0; i < 4; ++i) c.U32();  // channel, attachment, metadata, chunk counts
      c.U64();
      c.U64();
      Cursor m = c.Sub32();
      while (!m.bad() && !m.done()) {
        const uint16_t ch = m.U16();
        const uint64_t count = m.U64();
        if (!m.bad()) stat_counts_[ch] = count;
      }
      if (c.bad() || m.bad()) return Err(at, "Statistics record shorter than its fields");
      have_stats = true;
      has_stat_counts_ = true;
    } else if (op == mf::kChunkIndex) {
      Block b;
      b.start_ns = static_cast<int64_t>(c.U64());
      b.end_ns = static_cast<int64_t>(c.U64());
      b.offset = c.U64();
      b.length = c.U64();
      Cursor m = c.Sub32();
      uint64_t min_index = UINT64_MAX;
      while (!m.bad() && !m.done()) {
        const uint16_t ch = m.U16();
        const uint64_t off = m.U64();
        if (m.bad()) break;
        b.channels.push_back(ch);
        indexed_channels.insert(ch);
        min_index = std::min(min_index, off);
      }
      const uint64_t index_length = c.U64();
      const std::string compression(c.Str());
      c.U64();
      c.U64();
      if (c.bad() || m.bad()) return Err(at, "ChunkIndex record shorter than its fields");
      if (b.offset < sizeof(mf::kMagic) || b.offset > summary_start ||
          b.length > summary_start - b.offset || b.length < mf::kRecordHeaderBytes) {
        return Err(at, fmt::format("ChunkIndex points at a chunk [{}, +{}) outside the data "
                                   "section (which ends at byte {})",
                                   b.offset, b.length, summary_start));
      }
      if (compression != "" && compression != "lz4" && compression != "zstd") {
        return Err(b.offset, fmt::format("chunk compressed with unknown compression '{}' "
                                         "(MCAP readers know '', lz4, zstd)", compression));
      }
      const uint64_t chunk_end = b.offset + b.length;
      if (index_length > 0 && !b.channels.empty() && min_index == chunk_end) {
        b.channels_known = true;
        HEED_RETURN_IF_ERROR(ReadMessageIndexes(chunk_end, index_length));
      }
      chunks.push_back(std::move(b));
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  for (uint16_t ch : indexed_channels) {
    if (!channels_.count(ch)) return Status::Ok();  // channels only inside chunks: scan
  }
  if (chunks.empty() && !(have_stats && stat_messages == 0)) return Status::Ok();  // scan
  if (channels_.empty() && !chunks.empty()) return Status::Ok();
  // Chunks without message indexes are counted by reading them once now.
  std::vector<uint8_t> raw, out;
  for (Block& b : chunks) {
    if (b.channels_known) continue;
    const uint8_t* records = nullptr;
    uint64_t records_size = 0;
    HEED_RETURN_IF_ERROR(Load(b, &raw, &out, &records, &records_size, opt_.max_held_chunk_bytes));
    b.channels.clear();
    uint64_t messages = 0;
    HEED_RETURN_IF_ERROR(TakeRecords(records, records_size,
                                     fmt::format("chunk at byte {}", b.offset), &b, &messages));
  }
  // Schemas the summary's channels name but the summary does not hold: inside the chunks
  // (the summary repeats channels, not schemas). Chunks are read in file order until found.
  auto missing = [&]() {
    for (const auto& [id, ch] : channels_) {
      if (ch.schema_id != 0 && !schemas_.count(ch.schema_id)) return true;
    }
    return false;
  };
  if (missing()) {
    std::vector<const Block*> order;
    for (const Block& b : chunks) order.push_back(&b);
    std::sort(order.begin(), order.end(),
              [](const Block* a, const Block* b) { return a->offset < b->offset; });
    for (const Block* b : order) {
      if (!missing()) break;
      const uint8_t* records = nullptr;
      uint64_t records_size = 0;
      HEED_RETURN_IF_ERROR(
          Load(*b, &raw, &out, &records, &records_size, opt_.max_held_chunk_bytes));
      HEED_RETURN_IF_ERROR(TakeSchemas(records, records_size, b->offset));
    }
  }
  *indexed = true;
  *blocks = std::move(chunks);
  return Status::Ok();
}

Status File::ReadMessageIndexes(uint64_t chunk_end, uint64_t length) {
  if (length > opt_.max_record_bytes || chunk_end > size_ || length > size_ - chunk_end) {
    return Err(chunk_end, fmt::format("message indexes of {} bytes run past the file or exceed "
                                      "max_record_bytes", length));
  }
  std::vector<uint8_t> buf;
  HEED_RETURN_IF_ERROR(ReadAt(chunk_end, length, &buf));
  uint64_t pos = 0;
  while (pos + mf::kRecordHeaderBytes <= length) {
    const uint8_t op = buf[pos];
    const uint64_t len = mf::LoadU64(buf.data() + pos + 1);
    if (len > length - pos - mf::kRecordHeaderBytes) {
      return Err(chunk_end + pos, "MessageIndex record runs past its chunk's index section");
    }
    if (op == mf::kMessageIndex) {
      Cursor c(buf.data() + pos + mf::kRecordHeaderBytes, len);
      const uint16_t ch = c.U16();
      Cursor e = c.Sub32();
      if (c.bad() || e.left() % 16 != 0) {
        return Err(chunk_end + pos, "MessageIndex record with a malformed entry array");
      }
      ChannelStat& s = stats_[ch];
      while (!e.done()) {
        const int64_t t = static_cast<int64_t>(e.U64());
        e.U64();
        s.Add(t);
      }
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  return Status::Ok();
}

Result<ChunkHeader> File::ParseChunk(const uint8_t* content, uint64_t n, uint64_t at) const {
  Cursor c(content, n);
  ChunkHeader h;
  h.start_ns = static_cast<int64_t>(c.U64());
  h.end_ns = static_cast<int64_t>(c.U64());
  h.uncompressed_size = c.U64();
  h.uncompressed_crc = c.U32();
  h.compression = c.Str();
  h.records_size = c.U64();
  if (c.bad() || h.records_size > c.left()) {
    return Err(at, fmt::format("Chunk record: records length {} exceeds the record",
                               h.records_size));
  }
  h.records = c.here();
  if (h.compression != "" && h.compression != "lz4" && h.compression != "zstd") {
    return Err(at, fmt::format("chunk compressed with unknown compression '{}' (MCAP readers "
                               "know '', lz4, zstd)", h.compression));
  }
  if (h.uncompressed_size > opt_.max_record_bytes) {
    return Err(at, fmt::format("chunk's uncompressed size {} exceeds max_record_bytes {}",
                               h.uncompressed_size, opt_.max_record_bytes));
  }
  if (h.compression.empty() && h.uncompressed_size != h.records_size) {
    return Err(at, fmt::format("uncompressed chunk of {} bytes says its size is {}",
                               h.records_size, h.uncompressed_size));
  }
  return h;
}

Status File::Decompress(const ChunkHeader& h, uint64_t at, std::vector<uint8_t>* out,
                        uint64_t limit) const {
  const std::string where = fmt::format("chunk at byte {} ({})", at, h.compression);
  const uint64_t want = h.uncompressed_size;
  uint64_t produced = 0;
  // The buffer grows with what the data yields: a chunk that declares 1 GiB but holds 3 KB
  // allocates about what it holds.
  auto grow = [&]() -> Status {
    if (out->size() > produced && produced < want) return Status::Ok();
    if (produced >= want) {
      return Err(at, fmt::format("{}: decompresses to more than the {} bytes the chunk says",
                                 where, want));
    }
    const uint64_t next =
        std::min(want, out->empty() ? std::max<uint64_t>(1ull << 20, 4 * h.records_size)
                                    : 2 * out->size());
    if (next > limit) {
      return Err(at, fmt::format("{}: {}", where,
                                 BudgetError(opt_.max_held_chunk_bytes,
                                             g_held_chunk_bytes.load(std::memory_order_relaxed))));
    }
    out->resize(next);
    return Status::Ok();
  };
  if (h.compression == "zstd") {
    ZSTD_DCtx* ctx = ZSTD_createDCtx();
    if (ctx == nullptr) return Err(at, where + ": zstd: cannot create a decompression context");
    ZSTD_inBuffer in{h.records, h.records_size, 0};
    Status st = Status::Ok();
    while (true) {
      if (produced == std::min<uint64_t>(out->size(), want) && produced < want) {
        st = grow();
        if (!st.ok()) break;
      }
      ZSTD_outBuffer o{out->data(), std::min<uint64_t>(out->size(), want), produced};
      const size_t in_before = in.pos;
      const size_t r = ZSTD_decompressStream(ctx, &o, &in);
      if (ZSTD_isError(r)) {
        st = Err(at, fmt::format("{}: zstd: {}", where, ZSTD_getErrorName(r)));
        break;
      }
      const bool progress = o.pos != produced || in.pos != in_before;
      produced = o.pos;
      if (r == 0 && in.pos == in.size) break;
      if (!progress) {
        st = produced >= want
                 ? Err(at, fmt::format("{}: decompresses to more than the {} bytes the chunk "
                                       "says", where, want))
                 : Err(at, where + ": zstd frame is truncated");
        break;
      }
    }
    ZSTD_freeDCtx(ctx);
    HEED_RETURN_IF_ERROR(st);
  } else {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
      return Err(at, where + ": lz4: cannot create a decompression context");
    }
    uint64_t in = 0;
    size_t r = 1;
    Status st = Status::Ok();
    while (true) {
      if (produced == std::min<uint64_t>(out->size(), want) && produced < want) {
        st = grow();
        if (!st.ok()) break;
      }
      size_t dst = std::min<uint64_t>(out->size(), want) - produced, src = h.records_size - in;
      r = LZ4F_decompress(ctx, out->data() + produced, &dst, h.records + in, &src, nullptr);
      if (LZ4F_isError(r)) break;
      in += src;
      produced += dst;
      if (r == 0 || (src == 0 && dst == 0) || (in == h.records_size && dst == 0)) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    HEED_RETURN_IF_ERROR(st);
    if (LZ4F_isError(r)) return Err(at, fmt::format("{}: lz4: {}", where, LZ4F_getErrorName(r)));
    if (r != 0) {
      return produced >= want
                 ? Err(at, fmt::format("{}: decompresses to more than the {} bytes the chunk "
                                       "says", where, want))
                 : Err(at, where + ": lz4 frame is truncated");
    }
  }
  if (produced != want) {
    return Err(at, fmt::format("{}: decompressed to {} bytes, the chunk says {}", where,
                               produced, want));
  }
  return Status::Ok();
}

// Reads a block and returns its records (decompressed and CRC-checked for a chunk).
Status File::Load(const Block& b, std::vector<uint8_t>* raw, std::vector<uint8_t>* out,
                  const uint8_t** records, uint64_t* records_size, uint64_t limit) {
  if (b.length > opt_.max_record_bytes + mf::kRecordHeaderBytes) {
    return Err(b.offset, fmt::format("chunk of {} bytes exceeds max_record_bytes {}", b.length,
                                     opt_.max_record_bytes));
  }
  HEED_RETURN_IF_ERROR(ReadAt(b.offset, b.length, raw));
  if (!b.chunk) {
    *records = raw->data();
    *records_size = b.length;
    return Status::Ok();
  }
  const uint8_t* p = raw->data();
  if (p[0] != mf::kChunk || mf::LoadU64(p + 1) != b.length - mf::kRecordHeaderBytes) {
    return Err(b.offset, fmt::format("the chunk index points at a {} record of {} bytes, not a "
                                     "Chunk of {} bytes (corrupt file)",
                                     OpName(p[0]), mf::LoadU64(p + 1),
                                     b.length - mf::kRecordHeaderBytes));
  }
  auto h = ParseChunk(p + mf::kRecordHeaderBytes, b.length - mf::kRecordHeaderBytes, b.offset);
  if (!h.ok()) return h.status();
  if (h->compression.empty()) {
    *records = h->records;
  } else {
    HEED_RETURN_IF_ERROR(Decompress(*h, b.offset, out, limit));
    *records = out->data();
  }
  *records_size = h->uncompressed_size;
  if (opt_.check_crc && h->uncompressed_crc != 0) {
    const uint32_t crc = mf::Crc32(0, *records, *records_size);
    if (crc != h->uncompressed_crc) {
      return Err(b.offset, fmt::format("chunk at byte {}: CRC {} of its {} bytes does not match "
                                       "the recorded {} (corrupt chunk)",
                                       b.offset, Hex32(crc), *records_size,
                                       Hex32(h->uncompressed_crc)));
    }
  }
  return Status::Ok();
}

Status File::TakeRecords(const uint8_t* p, uint64_t n, const std::string& where, Block* b,
                         uint64_t* messages) {
  std::set<uint16_t> channels(b->channels.begin(), b->channels.end());
  uint64_t pos = 0;
  bool first = true;
  const uint64_t at = b->offset;
  while (pos < n) {
    if (n - pos < mf::kRecordHeaderBytes) {
      return Err(at, where + ": ends inside a record header");
    }
    const uint8_t op = p[pos];
    const uint64_t len = mf::LoadU64(p + pos + 1);
    if (len > n - pos - mf::kRecordHeaderBytes) {
      return Err(at, fmt::format("{}: {} record of {} bytes runs past its end", where,
                                 OpName(op), len));
    }
    Cursor c(p + pos + mf::kRecordHeaderBytes, len);
    if (op == mf::kSchema) {
      HEED_RETURN_IF_ERROR(AddSchema(c, at));
    } else if (op == mf::kChannel) {
      HEED_RETURN_IF_ERROR(AddChannel(c, at));
    } else if (op == mf::kMessage) {
      if (len < mf::kMessagePrefixBytes) return Err(at, where + ": Message record too short");
      const uint16_t ch = mf::LoadU16(c.here());
      const int64_t t = static_cast<int64_t>(mf::LoadU64(c.here() + 6));
      stats_[ch].Add(t);
      ++*messages;
      channels.insert(ch);
      if (first || t < b->start_ns) b->start_ns = t;
      if (first || t > b->end_ns) b->end_ns = t;
      first = false;
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  b->channels.assign(channels.begin(), channels.end());
  b->channels_known = true;
  return Status::Ok();
}

Status File::TakeSchemas(const uint8_t* p, uint64_t n, uint64_t at) {
  uint64_t pos = 0;
  while (pos < n) {
    if (n - pos < mf::kRecordHeaderBytes) {
      return Err(at, fmt::format("chunk at byte {}: ends inside a record header", at));
    }
    const uint8_t op = p[pos];
    const uint64_t len = mf::LoadU64(p + pos + 1);
    if (len > n - pos - mf::kRecordHeaderBytes) {
      return Err(at, fmt::format("chunk at byte {}: {} record of {} bytes runs past its end", at,
                                 OpName(op), len));
    }
    if (op == mf::kSchema) {
      HEED_RETURN_IF_ERROR(AddSchema(Cursor(p + pos + mf::kRecordHeaderBytes, len), at));
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  return Status::Ok();
}

Status File::Scan(uint64_t end, bool closed, uint32_t index, std::vector<Block>* blocks) {
  uint64_t pos = sizeof(mf::kMagic);
  uint32_t crc = opt_.check_crc ? mf::Crc32(0, mf::kMagic, sizeof(mf::kMagic)) : 0;
  std::optional<Block> run;
  uint64_t messages = 0;
  bool saw_header = false;
  auto close_run = [&]() {
    if (run) blocks->push_back(std::move(*run));
    run.reset();
  };
  while (pos < end) {
    const uint64_t left = end - pos;
    std::string cut;
    uint64_t len = 0;
    uint8_t op = 0;
    if (left < mf::kRecordHeaderBytes) {
      cut = "inside a record header";
    } else {
      auto hdr = Window(pos, mf::kRecordHeaderBytes);
      if (!hdr.ok()) return hdr.status();
      op = (*hdr)[0];
      len = mf::LoadU64(*hdr + 1);
      if (len > opt_.max_record_bytes) {
        return Err(pos, fmt::format("{} record's length {} exceeds max_record_bytes {} (corrupt "
                                    "length field)", OpName(op), len, opt_.max_record_bytes));
      }
      if (len > left - mf::kRecordHeaderBytes) {
        cut = fmt::format("inside a {} record of {} bytes", OpName(op), len);
      }
    }
    if (!cut.empty()) {
      if (closed) {
        return Err(pos, fmt::format("data section ends {} (the file is closed at byte {}: "
                                    "corrupt length field)", cut, end));
      }
      if (!saw_header) return Err(pos, "file cut short before the end of its Header record");
      warnings_.push_back(fmt::format("file ends at byte {} {} starting at byte {} (cut "
                                      "short): read the {} messages before it",
                                      end, cut, pos, messages));
      break;
    }
    const uint64_t total = mf::kRecordHeaderBytes + len;
    if (op == mf::kDataEnd) {
      auto rec = Window(pos, total);
      if (!rec.ok()) return rec.status();
      const uint32_t want = len >= 4 ? mf::LoadU32(*rec + mf::kRecordHeaderBytes) : 0;
      if (opt_.check_crc && want != 0 && want != crc) {
        return Err(pos, fmt::format("data section CRC {} does not match DataEnd's {} (corrupt "
                                    "file)", Hex32(crc), Hex32(want)));
      }
      break;
    }
    if (op == mf::kFooter) break;
    if (op == mf::kChunk) {
      close_run();
      Block b;
      b.file = index;
      b.offset = pos;
      b.length = total;
      const uint8_t* records = nullptr;
      uint64_t records_size = 0;
      // Decompressed and checked now: the scan counts the chunk's messages.
      HEED_RETURN_IF_ERROR(Load(b, &chunk_raw_, &chunk_out_, &records, &records_size,
                                opt_.max_held_chunk_bytes));
      if (opt_.check_crc) crc = mf::Crc32(crc, chunk_raw_.data(), total);
      HEED_RETURN_IF_ERROR(TakeRecords(records, records_size,
                                       fmt::format("chunk at byte {}", pos), &b, &messages));
      if (!b.channels.empty()) blocks->push_back(std::move(b));
      pos += total;
      continue;
    }
    const bool need_content = opt_.check_crc || op == mf::kSchema || op == mf::kChannel ||
                              op == mf::kMessage || op == mf::kHeader;
    const uint8_t* rec = nullptr;
    if (need_content) {
      auto w = Window(pos, total);
      if (!w.ok()) return w.status();
      rec = *w;
      if (opt_.check_crc) crc = mf::Crc32(crc, rec, total);
    }
    Cursor c(rec ? rec + mf::kRecordHeaderBytes : nullptr, rec ? len : 0);
    switch (op) {
      case mf::kHeader:
        saw_header = true;
        break;
      case mf::kSchema:
        HEED_RETURN_IF_ERROR(AddSchema(c, pos));
        break;
      case mf::kChannel:
        HEED_RETURN_IF_ERROR(AddChannel(c, pos));
        break;
      case mf::kMessage: {
        if (len < mf::kMessagePrefixBytes) return Err(pos, "Message record too short");
        if (run && pos + total - run->offset > kRunBytes) close_run();
        if (!run) {
          run = Block{};
          run->file = index;
          run->chunk = false;
          run->offset = pos;
        }
        const uint16_t ch = mf::LoadU16(c.here());
        const int64_t t = static_cast<int64_t>(mf::LoadU64(c.here() + 6));
        if (run->length == 0 || t < run->start_ns) run->start_ns = t;
        if (run->length == 0 || t > run->end_ns) run->end_ns = t;
        run->length = pos + total - run->offset;
        if (std::find(run->channels.begin(), run->channels.end(), ch) == run->channels.end()) {
          run->channels.push_back(ch);
        }
        run->channels_known = true;
        stats_[ch].Add(t);
        ++messages;
        break;
      }
      default:
        break;  // indexes, attachments, metadata, unknown opcodes: not needed to read
    }
    if (op != mf::kMessage && op != mf::kSchema && op != mf::kChannel &&
        op != mf::kMessageIndex) {
      close_run();
    }
    pos += total;
  }
  close_run();
  return Status::Ok();
}

Status File::ReadExtras(std::optional<uint64_t> footer_at, uint64_t summary_start,
                        bool with_data, McapExtras* out) {
  auto attachment = [&](const uint8_t* p, uint64_t len, uint64_t at) -> Status {
    Cursor c(p, len);
    McapAttachment a;
    a.log_time_ns = static_cast<int64_t>(c.U64());
    a.create_time_ns = static_cast<int64_t>(c.U64());
    a.name = c.Str();
    a.media_type = c.Str();
    a.data_bytes = c.U64();
    if (c.bad() || a.data_bytes > c.left()) {
      return Err(at, "Attachment record shorter than its fields");
    }
    if (with_data) a.data.assign(c.here(), c.here() + a.data_bytes);
    out->attachments.push_back(std::move(a));
    return Status::Ok();
  };
  auto metadata = [&](const uint8_t* p, uint64_t len, uint64_t at) -> Status {
    Cursor c(p, len);
    McapMetadata m;
    m.name = c.Str();
    Cursor kv = c.Sub32();
    while (!kv.bad() && !kv.done()) {
      std::string k(kv.Str());
      std::string v(kv.Str());
      if (!kv.bad()) m.entries.emplace_back(std::move(k), std::move(v));
    }
    if (c.bad() || kv.bad()) return Err(at, "Metadata record shorter than its fields");
    out->metadata.push_back(std::move(m));
    return Status::Ok();
  };
  std::vector<uint8_t> buf;
  // The summary's indexes, when its statistics say they are all there.
  if (footer_at && summary_start != 0) {
    const uint64_t n = *footer_at - summary_start;
    if (n > opt_.max_record_bytes) {
      return Err(summary_start, fmt::format("summary section of {} bytes exceeds "
                                            "max_record_bytes {}", n, opt_.max_record_bytes));
    }
    HEED_RETURN_IF_ERROR(ReadAt(summary_start, n, &buf));
    std::optional<std::pair<uint32_t, uint32_t>> counts;  // attachments, metadata
    std::vector<std::pair<uint8_t, std::pair<uint64_t, uint64_t>>> index;  // op, offset, length
    for (uint64_t pos = 0; pos + mf::kRecordHeaderBytes <= n;) {
      const uint8_t op = buf[pos];
      const uint64_t len = mf::LoadU64(buf.data() + pos + 1);
      if (len > n - pos - mf::kRecordHeaderBytes) break;
      Cursor c(buf.data() + pos + mf::kRecordHeaderBytes, len);
      if (op == mf::kStatistics) {
        c.U64();
        c.U16();
        c.U32();
        const uint32_t attachments = c.U32();
        const uint32_t meta = c.U32();
        if (!c.bad()) counts = std::make_pair(attachments, meta);
      } else if (op == mf::kAttachmentIndex || op == mf::kMetadataIndex) {
        const uint64_t offset = c.U64();
        const uint64_t length = c.U64();
        if (!c.bad()) index.push_back({op, {offset, length}});
      }
      pos += mf::kRecordHeaderBytes + len;
    }
    if (counts) {
      uint32_t na = 0, nm = 0;
      for (const auto& e : index) (e.first == mf::kAttachmentIndex ? na : nm)++;
      if (na == counts->first && nm == counts->second) {
        for (const auto& [op, where] : index) {
          const auto [offset, length] = where;
          if (length < mf::kRecordHeaderBytes || length > opt_.max_record_bytes) {
            return Err(offset, "attachment or metadata index points at a record of a bad size");
          }
          HEED_RETURN_IF_ERROR(ReadAt(offset, length, &buf));
          const uint8_t want = op == mf::kAttachmentIndex ? mf::kAttachment : mf::kMetadata;
          if (buf[0] != want || mf::LoadU64(buf.data() + 1) != length - mf::kRecordHeaderBytes) {
            return Err(offset, fmt::format("the summary's index points at a {} record, not {}",
                                           OpName(buf[0]), OpName(want)));
          }
          const uint8_t* p = buf.data() + mf::kRecordHeaderBytes;
          HEED_RETURN_IF_ERROR(want == mf::kAttachment
                                   ? attachment(p, length - mf::kRecordHeaderBytes, offset)
                                   : metadata(p, length - mf::kRecordHeaderBytes, offset));
        }
        return Status::Ok();
      }
    }
  }
  // A scan of the data section's records (chunks skipped).
  const uint64_t end = footer_at ? (summary_start != 0 ? summary_start : *footer_at) : size_;
  uint8_t hdr[mf::kRecordHeaderBytes];
  for (uint64_t pos = sizeof(mf::kMagic); end - pos >= mf::kRecordHeaderBytes;) {
    HEED_RETURN_IF_ERROR(ReadAt(pos, mf::kRecordHeaderBytes, &buf));
    std::memcpy(hdr, buf.data(), sizeof(hdr));
    const uint8_t op = hdr[0];
    const uint64_t len = mf::LoadU64(hdr + 1);
    if (op == mf::kDataEnd || op == mf::kFooter) break;
    if (len > end - pos - mf::kRecordHeaderBytes) break;  // cut short: what came before
    if (op == mf::kAttachment || op == mf::kMetadata) {
      if (len > opt_.max_record_bytes) {
        return Err(pos, fmt::format("{} record's length {} exceeds max_record_bytes {}",
                                    OpName(op), len, opt_.max_record_bytes));
      }
      HEED_RETURN_IF_ERROR(ReadAt(pos + mf::kRecordHeaderBytes, len, &buf));
      HEED_RETURN_IF_ERROR(op == mf::kAttachment ? attachment(buf.data(), len, pos)
                                                 : metadata(buf.data(), len, pos));
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------

bool IsServiceEvent(const std::string& topic, const std::string& type) {
  constexpr std::string_view kSuffix = "/_service_event";
  if (topic.size() >= kSuffix.size() &&
      topic.compare(topic.size() - kSuffix.size(), kSuffix.size(), kSuffix) == 0) {
    return true;
  }
  const size_t srv = type.find("/srv/");
  return srv != std::string::npos && type.size() >= 6 &&
         type.compare(type.size() - 6, 6, "_Event") == 0;
}

class McapRecording : public Recording {
 public:
  McapRecording(std::string path, const McapReaderOptions& options)
      : path_(std::move(path)), opt_(options) {}
  const std::string& path() const override { return path_; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }
  Result<ReadSummary> Read(const std::vector<bool>& selected, const MessageSink& sink) override;

  Status AddFiles(const std::vector<std::string>& paths);
  void CrossCheck(const std::map<std::string, uint64_t>& counts, const std::string& source);

 private:
  struct Loaded {
    const Block* block = nullptr;
    std::vector<uint8_t> raw, out;
    const uint8_t* records = nullptr;
    struct Entry {
      int64_t t;
      uint64_t off;  // of the message data in records
      uint64_t len;
      uint32_t topic;
    };
    std::vector<Entry> entries;
    size_t next = 0;
    uint64_t accounted = 0;  // bytes counted in g_held_chunk_bytes
    Loaded() = default;
    Loaded(const Loaded&) = delete;
    Loaded& operator=(const Loaded&) = delete;
    ~Loaded() { g_held_chunk_bytes.fetch_sub(accounted, std::memory_order_relaxed); }
    void Account() {
      const uint64_t now = raw.capacity() + out.capacity() + entries.capacity() * sizeof(Entry);
      g_held_chunk_bytes.fetch_add(now - accounted, std::memory_order_relaxed);  // mod 2^64
      accounted = now;
    }
    void FreeIfLarge() {
      if (raw.capacity() + out.capacity() + entries.capacity() * sizeof(Entry) > (8u << 20)) {
        std::vector<uint8_t>().swap(raw);
        std::vector<uint8_t>().swap(out);
        std::vector<Entry>().swap(entries);
        Account();
      }
    }
  };
  Status Fill(Loaded* l, const std::vector<int32_t>& want_of_file);
  // The channel -> topic map of every file restricted to `topics` (others -2).
  std::vector<std::vector<int32_t>> Want(const std::vector<bool>& topics) const;
  // The decoders of json and protobuf channels (TopicInfo::undecodable set when they fail).
  void MakeTranscoders(const std::vector<std::pair<uint32_t, const SchemaRec*>>& pending);

  std::string path_;
  McapReaderOptions opt_;
  std::vector<TopicInfo> topics_;
  std::vector<std::string> warnings_;
  std::vector<std::unique_ptr<File>> files_;
  std::vector<std::vector<int32_t>> topic_of_;  // per file: channel id -> topic, -1 unknown,
                                                // -2 skipped (service event)
  std::vector<Block> blocks_;  // in (first log time, file order)
  std::vector<std::unique_ptr<internal::MessageTranscoder>> transcoders_;  // per topic, or null
  std::vector<uint8_t> transcoded_;  // the message rewritten as CDR
};

// "topic /x: message encoding 'a' (schema encoding 'c') is not supported (...)", or "" when
// heed reads the pair.
std::string Unsupported(const std::string& topic, const std::string& msg, const SchemaRec* s) {
  const std::string schema = s ? s->encoding : "";
  if ((msg == "cdr" && schema == "ros2msg") || (msg == "ros1" && schema == "ros1msg") ||
      (msg == "json" && (schema == "jsonschema" || schema.empty())) ||
      (msg == "protobuf" && schema == "protobuf")) {
    return "";
  }
  const bool known = msg == "cdr" || msg == "ros1" || msg == "json" || msg == "protobuf";
  return fmt::format("topic {}: message encoding '{}' ({}) is not supported ({})", topic, msg,
                     s ? fmt::format("schema encoding '{}'", schema) : "no schema",
                     known ? "cdr is read with ros2msg schemas, ros1 with ros1msg, json with "
                             "jsonschema or none, protobuf with protobuf"
                           : "ros1, cdr, json, protobuf are");
}

Status McapRecording::AddFiles(const std::vector<std::string>& paths) {
  std::map<std::tuple<std::string, std::string, std::string>, uint32_t> topic_index;
  std::set<std::string> skipped;
  std::vector<std::pair<uint32_t, const SchemaRec*>> pending;  // json / protobuf topics
  for (const std::string& p : paths) {
    const uint32_t fi = static_cast<uint32_t>(files_.size());
    files_.push_back(std::make_unique<File>(p, opt_));
    File& f = *files_.back();
    const Status opened = f.Open(fi, &blocks_);
    f.FreeScanBuffers();
    HEED_RETURN_IF_ERROR(opened);
    for (const std::string& w : f.warnings()) {
      warnings_.push_back(p == path_ ? w : fs::path(p).filename().string() + ": " + w);
    }
    std::vector<int32_t> topic_of(65536, -1);
    for (const auto& [id, ch] : f.channels()) {
      const SchemaRec* s = nullptr;
      if (ch.schema_id != 0) {
        auto it = f.schemas().find(ch.schema_id);
        if (it == f.schemas().end()) {
          return InvalidInput(fmt::format("{}: channel {} ({}) refers to schema {}, which the "
                                          "file does not define", p, id, ch.topic, ch.schema_id));
        }
        s = &it->second;
      }
      const std::string type = s ? s->name : "";
      if (IsServiceEvent(ch.topic, type)) {
        topic_of[id] = -2;
        skipped.insert(ch.topic);
        continue;
      }
      const std::string encoding = ch.message_encoding + "/" + (s ? s->encoding : "");
      auto key = std::make_tuple(ch.topic, type, encoding);
      auto [it, fresh] = topic_index.emplace(key, static_cast<uint32_t>(topics_.size()));
      if (fresh) {
        TopicInfo t;
        t.name = ch.topic;
        t.type = type;
        t.format = ch.message_encoding == "ros1" ? WireFormat::kRos1 : WireFormat::kCdr;
        t.encoding = encoding;
        if (s) t.definition = s->data;
        t.undecodable = Unsupported(ch.topic, ch.message_encoding, s);
        if (t.undecodable.empty() &&
            (ch.message_encoding == "json" || ch.message_encoding == "protobuf")) {
          pending.emplace_back(static_cast<uint32_t>(topics_.size()), s);
        }
        topics_.push_back(std::move(t));
      }
      topic_of[id] = static_cast<int32_t>(it->second);
      TopicInfo& t = topics_[it->second];
      auto st = f.stats().find(id);
      if (st != f.stats().end() && st->second.count > 0) {
        const ChannelStat& cs = st->second;
        if (t.message_count == 0 || cs.first < t.first_log_time_ns) t.first_log_time_ns = cs.first;
        if (t.message_count == 0 || cs.last > t.last_log_time_ns) t.last_log_time_ns = cs.last;
      }
      uint64_t count = st != f.stats().end() ? st->second.count : 0;
      if (f.has_stat_counts()) {
        auto sc = f.stat_counts().find(id);
        count = sc != f.stat_counts().end() ? sc->second : 0;
      }
      t.message_count += count;
    }
    topic_of_.push_back(std::move(topic_of));
  }
  if (!skipped.empty()) {
    std::string list;
    for (const auto& s : skipped) list += (list.empty() ? "" : ", ") + s;
    warnings_.push_back(fmt::format("skipped {} rosbag2 service-event channel(s): {}",
                                    skipped.size(), list));
  }
  // File order ranks (ties in log time), then log-time order of first messages.
  std::sort(blocks_.begin(), blocks_.end(), [](const Block& a, const Block& b) {
    return std::tie(a.file, a.offset) < std::tie(b.file, b.offset);
  });
  for (size_t i = 0; i < blocks_.size(); ++i) blocks_[i].seq = static_cast<uint32_t>(i);
  std::stable_sort(blocks_.begin(), blocks_.end(),
                   [](const Block& a, const Block& b) { return a.start_ns < b.start_ns; });
  transcoders_.resize(topics_.size());
  if (!opt_.raw_messages) MakeTranscoders(pending);
  return Status::Ok();
}

std::vector<std::vector<int32_t>> McapRecording::Want(const std::vector<bool>& topics) const {
  std::vector<std::vector<int32_t>> want(files_.size());
  for (size_t fi = 0; fi < files_.size(); ++fi) {
    want[fi] = topic_of_[fi];
    for (int32_t& t : want[fi]) {
      if (t >= 0 && !topics[static_cast<size_t>(t)]) t = -2;
    }
  }
  return want;
}

void McapRecording::MakeTranscoders(
    const std::vector<std::pair<uint32_t, const SchemaRec*>>& pending) {
  for (const auto& [topic, s] : pending) {
    TopicInfo& t = topics_[topic];
    const std::string msg = t.encoding.substr(0, t.encoding.find('/'));
    Result<std::unique_ptr<internal::MessageTranscoder>> made = InvalidInput("");
    if (msg == "protobuf") {
      made = internal::MakeProtobufTranscoder(s->name, s->data);
    } else if (s != nullptr && s->encoding == "jsonschema") {
      made = internal::MakeJsonTranscoder(t.name, s->name, s->encoding, s->data, {});
    } else {
      // Schemaless: the shapes of the topic's messages in the first block holding any (at
      // most 1000 of them).
      std::vector<bool> only(topics_.size(), false);
      only[topic] = true;
      const auto want = Want(only);
      Loaded l;
      std::vector<std::span<const uint8_t>> samples;
      Status st = Status::Ok();
      for (const Block& b : blocks_) {
        bool has = !b.channels_known;
        for (uint16_t ch : b.channels) has = has || want[b.file][ch] >= 0;
        if (!has) continue;
        l.block = &b;
        st = Fill(&l, want[b.file]);
        if (!st.ok() || !l.entries.empty()) break;
      }
      if (st.ok()) {
        for (size_t i = 0; i < l.entries.size() && i < 1000; ++i) {
          samples.emplace_back(l.records + l.entries[i].off, l.entries[i].len);
        }
        made = internal::MakeJsonTranscoder(t.name, s ? s->name : "", "", "", samples);
      } else {
        made = st;
      }
    }
    if (!made.ok()) {
      t.undecodable = fmt::format("topic {}: {} schema{}: {}", t.name, msg,
                                  t.type.empty() ? "" : " '" + t.type + "'",
                                  made.status().message());
      continue;
    }
    t.type = (*made)->type();
    t.definition = (*made)->definition();
    t.format = WireFormat::kCdr;
    transcoders_[topic] = std::move(*made);
  }
}

void McapRecording::CrossCheck(const std::map<std::string, uint64_t>& counts,
                               const std::string& source) {
  for (const auto& [name, n] : counts) {
    uint64_t have = 0;
    bool found = false;
    for (const TopicInfo& t : topics_) {
      if (t.name == name) {
        have += t.message_count;
        found = true;
      }
    }
    if ((found || n > 0) && have != n && !IsServiceEvent(name, "")) {
      warnings_.push_back(fmt::format("{} says topic {} has {} messages, the files hold {}",
                                      source, name, n, have));
    }
  }
}

Status McapRecording::Fill(Loaded* l, const std::vector<int32_t>& want) {
  const Block& b = *l->block;
  File& f = *files_[b.file];
  uint64_t n = 0;
  // The budget left for this block, the others held counted.
  const uint64_t budget = opt_.max_held_chunk_bytes;
  const uint64_t others = g_held_chunk_bytes.load(std::memory_order_relaxed) - l->accounted;
  const uint64_t raw_bytes = std::max<uint64_t>(l->raw.capacity(), b.length);
  if (others > budget || raw_bytes > budget - others) {
    return f.Err(b.offset, BudgetError(budget, others));
  }
  HEED_RETURN_IF_ERROR(
      f.Load(b, &l->raw, &l->out, &l->records, &n, budget - others - raw_bytes));
  const uint8_t* p = l->records;
  const uint64_t base = b.chunk ? 0 : b.offset;
  const std::string where = b.chunk ? fmt::format("chunk at byte {}", b.offset) : "";
  l->entries.clear();
  l->next = 0;
  uint64_t pos = 0;
  bool sorted = true;
  while (pos < n) {
    if (n - pos < mf::kRecordHeaderBytes) {
      return f.Err(b.chunk ? b.offset : base + pos, where + " ends inside a record header");
    }
    const uint8_t op = p[pos];
    const uint64_t len = mf::LoadU64(p + pos + 1);
    if (len > n - pos - mf::kRecordHeaderBytes) {
      return f.Err(b.chunk ? b.offset : base + pos,
                   fmt::format("{} record of {} bytes runs past {}", OpName(op), len,
                               b.chunk ? "its chunk" : "the data read"));
    }
    if (op == mf::kMessage) {
      if (len < mf::kMessagePrefixBytes) return f.Err(base + pos, "Message record too short");
      const uint8_t* m = p + pos + mf::kRecordHeaderBytes;
      const uint16_t ch = mf::LoadU16(m);
      const int32_t topic = want[ch];
      if (topic == -1) {
        return f.Err(b.chunk ? b.offset : base + pos,
                     fmt::format("{}{}message on channel {}, which no Channel record defines",
                                 where, where.empty() ? "" : ": ", ch));
      }
      if (topic >= 0) {
        const int64_t t = static_cast<int64_t>(mf::LoadU64(m + 6));
        if (!l->entries.empty() && t < l->entries.back().t) sorted = false;
        l->entries.push_back({t, pos + mf::kRecordHeaderBytes + mf::kMessagePrefixBytes,
                              len - mf::kMessagePrefixBytes, static_cast<uint32_t>(topic)});
      }
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  if (!sorted) {
    std::stable_sort(l->entries.begin(), l->entries.end(),
                     [](const Loaded::Entry& a, const Loaded::Entry& b) { return a.t < b.t; });
  }
  l->Account();
  const uint64_t held = g_held_chunk_bytes.load(std::memory_order_relaxed);
  if (held > budget) return f.Err(b.offset, BudgetError(budget, held - l->accounted));
  return Status::Ok();
}

Result<ReadSummary> McapRecording::Read(const std::vector<bool>& selected,
                                        const MessageSink& sink) {
  if (!selected.empty() && selected.size() != topics_.size()) {
    return InvalidInput(fmt::format("{}: topic selection has {} entries for {} topics", path_,
                                    selected.size(), topics_.size()));
  }
  std::vector<bool> take(topics_.size());
  for (size_t i = 0; i < topics_.size(); ++i) {
    const bool decodable = opt_.raw_messages || topics_[i].undecodable.empty();
    if (!selected.empty() && selected[i] && !decodable) {
      return InvalidInput(fmt::format("{}: {}", path_, topics_[i].undecodable));
    }
    take[i] = decodable && (selected.empty() || selected[i]);
  }
  // Per file: channel -> topic to deliver, -2 known but not wanted, -1 unknown.
  const std::vector<std::vector<int32_t>> want = Want(take);
  std::vector<uint64_t> index(topics_.size(), 0);
  auto relevant = [&](const Block& b) {
    if (!b.channels_known) return true;
    for (uint16_t ch : b.channels) {
      if (want[b.file][ch] != -2) return true;  // wanted, or unknown (reported when read)
    }
    return false;
  };
  auto later = [](const Loaded* a, const Loaded* b) {
    const auto& x = a->entries[a->next];
    const auto& y = b->entries[b->next];
    if (x.t != y.t) return x.t > y.t;
    if (a->block->seq != b->block->seq) return a->block->seq > b->block->seq;
    return x.off > y.off;
  };
  std::priority_queue<Loaded*, std::vector<Loaded*>, decltype(later)> heap(later);
  std::vector<std::unique_ptr<Loaded>> pool;  // released buffers, reused
  std::vector<std::unique_ptr<Loaded>> live;
  ReadSummary summary;
  size_t next = 0;
  while (true) {
    while (next < blocks_.size() &&
           (heap.empty() || blocks_[next].start_ns <= heap.top()->entries[heap.top()->next].t)) {
      const Block& b = blocks_[next++];
      if (!relevant(b)) continue;
      std::unique_ptr<Loaded> l;
      if (!pool.empty()) {
        l = std::move(pool.back());
        pool.pop_back();
      } else {
        l = std::make_unique<Loaded>();
      }
      l->block = &b;
      HEED_RETURN_IF_ERROR(Fill(l.get(), want[b.file]));
      if (l->entries.empty()) {
        l->FreeIfLarge();
        pool.push_back(std::move(l));
        continue;
      }
      heap.push(l.get());
      live.push_back(std::move(l));
    }
    if (heap.empty()) break;
    Loaded* top = heap.top();
    heap.pop();
    const Loaded::Entry& e = top->entries[top->next++];
    RawMessage m;
    m.topic = e.topic;
    m.log_time_ns = e.t;
    const uint8_t* data = top->records + e.off;
    m.data = std::span<const uint8_t>(data, e.len);
    m.sequence = mf::LoadU32(data - 20);
    m.publish_time_ns = static_cast<int64_t>(mf::LoadU64(data - 8));
    if (internal::MessageTranscoder* tc = transcoders_[e.topic].get()) {
      const Status st = tc->Transcode(m.data, &transcoded_);
      if (!st.ok()) {
        return InvalidInput(fmt::format("{}: topic {} message {}: {}", path_,
                                        topics_[e.topic].name, index[e.topic], st.message()));
      }
      m.data = transcoded_;
    }
    ++index[e.topic];
    HEED_RETURN_IF_ERROR(sink(m));
    ++summary.messages;
    if (top->next < top->entries.size()) {
      heap.push(top);
    } else {
      auto it = std::find_if(live.begin(), live.end(),
                             [&](const std::unique_ptr<Loaded>& x) { return x.get() == top; });
      if (pool.size() < 2) {
        (*it)->FreeIfLarge();
        pool.push_back(std::move(*it));
      }
      live.erase(it);
    }
  }
  return summary;
}

Result<std::vector<std::string>> Rosbag2Files(const fs::path& dir,
                                              std::map<std::string, uint64_t>* counts) {
  const fs::path meta = dir / "metadata.yaml";
  YAML::Node root;
  try {
    root = YAML::LoadFile(meta.string());
  } catch (const YAML::Exception& e) {
    return InvalidInput(fmt::format("{}: line {}: {}", meta.string(), e.mark.line + 1, e.msg));
  }
  const YAML::Node info = root["rosbag2_bagfile_information"];
  if (!info || !info.IsMap()) {
    return InvalidInput(meta.string() + ": no rosbag2_bagfile_information map");
  }
  try {
    const std::string storage = info["storage_identifier"].as<std::string>("");
    if (storage != "mcap") {
      return InvalidInput(fmt::format("{}: storage_identifier '{}': only rosbag2's mcap storage "
                                      "is read (not sqlite3)", meta.string(), storage));
    }
    const std::string mode = info["compression_mode"].as<std::string>("");
    if (!mode.empty() && mode != "message") {
      return InvalidInput(fmt::format("{}: compression_mode '{}' (whole-file compression) is not "
                                      "supported: decompress the files first", meta.string(),
                                      mode));
    }
    if (mode == "message") {
      return InvalidInput(meta.string() + ": compression_mode 'message' (rosbag2-compressed "
                                          "messages) is not supported");
    }
    std::vector<std::string> files;
    const YAML::Node rel = info["relative_file_paths"];
    if (!rel || !rel.IsSequence() || rel.size() == 0) {
      return InvalidInput(meta.string() + ": relative_file_paths lists no files");
    }
    for (const auto& r : rel) {
      const fs::path p = dir / r.as<std::string>();
      std::error_code ec;
      if (!fs::is_regular_file(p, ec)) {
        return IoError(fmt::format("{}: lists {}, which is missing", meta.string(),
                                   r.as<std::string>()));
      }
      files.push_back(p.string());
    }
    for (const auto& t : info["topics_with_message_count"]) {
      (*counts)[t["topic_metadata"]["name"].as<std::string>()] +=
          t["message_count"].as<uint64_t>(0);
    }
    return files;
  } catch (const YAML::Exception& e) {
    return InvalidInput(fmt::format("{}: line {}: {}", meta.string(), e.mark.line + 1, e.msg));
  }
}

}  // namespace

Result<std::unique_ptr<Recording>> OpenMcap(const std::string& path,
                                            const McapReaderOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("McapReaderOptions: " + e);
  }
  std::error_code ec;
  const fs::path p(path);
  auto rec = std::make_unique<McapRecording>(path, options);
  if (fs::is_directory(p, ec)) {
    std::vector<std::string> files;
    std::map<std::string, uint64_t> counts;
    const bool has_meta = fs::exists(p / "metadata.yaml", ec);
    if (has_meta) {
      auto f = Rosbag2Files(p, &counts);
      if (!f.ok()) return f.status();
      files = std::move(*f);
    } else {
      for (const auto& e : fs::directory_iterator(p, ec)) {
        if (e.path().extension() == ".mcap") files.push_back(e.path().string());
      }
      std::sort(files.begin(), files.end());
      if (files.empty()) {
        return InvalidInput(path + ": a folder with neither metadata.yaml nor .mcap files");
      }
    }
    HEED_RETURN_IF_ERROR(rec->AddFiles(files));
    if (has_meta) rec->CrossCheck(counts, "metadata.yaml");
    return std::unique_ptr<Recording>(std::move(rec));
  }
  if (!fs::exists(p, ec)) return IoError(path + ": no such file or folder");
  HEED_RETURN_IF_ERROR(rec->AddFiles({path}));
  return std::unique_ptr<Recording>(std::move(rec));
}

Result<McapExtras> ReadMcapExtras(const std::string& file, const McapReaderOptions& options,
                                  bool with_data) {
  if (std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("McapReaderOptions: " + e);
  }
  File f(file, options);
  std::optional<uint64_t> footer_at;
  uint64_t summary_start = 0;
  uint32_t summary_crc = 0;
  HEED_RETURN_IF_ERROR(f.OpenFd(&footer_at, &summary_start, &summary_crc));
  McapExtras out;
  HEED_RETURN_IF_ERROR(f.ReadExtras(footer_at, summary_start, with_data, &out));
  return out;
}

}  // namespace heed::recording
