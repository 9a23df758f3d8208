// MCAP reader (https://mcap.dev/spec), see mcap.h.
//
// A file is cut into blocks, the units read at once: its chunks (from the summary's chunk
// indexes, or found by a scan) and runs of messages outside chunks (≤ kRunBytes each, found by
// a scan). Read() merges the blocks of every file of the recording by log time: blocks are
// taken in the order of their first log time and a block is loaded only once the earliest
// pending message is not earlier than its first log time, so only blocks whose time ranges
// overlap are read at the same time. A block whose messages are in log-time order (known from
// the scan, or from a first pass over it) is streamed (mcap_chunk_stream.h: a window of ≤ 8 MiB
// plus the record being read); one whose order is not known yet (indexed files) is held whole
// when it fits the budget, and one whose messages are out of order must be held whole. Every
// byte held counts against McapReaderOptions::max_held_chunk_bytes, shared by the process.
#include "heed/recording/mcap.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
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

#include "src/recording/mcap_chunk_stream.h"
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
// Indexed chunks alone in their time and at most this large are held whole, not streamed.
constexpr uint64_t kHoldWholeBytes = 64ull << 20;

namespace ms = mcap_stream;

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

using mf::OpName;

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
  uint64_t declared = 0;  // chunk: the uncompressed size its index gives (0: not known)
  // Whether its messages (all channels) are in log-time order in the file.
  enum class Order : uint8_t { kUnknown, kSorted, kUnsorted } order = Order::kUnknown;
  bool overlaps = false;  // its time range meets another block's
  uint64_t index_at = 0, index_length = 0;  // chunk: its message indexes (length 0: none)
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
  // What a ChunkStream reads for block `b`, and how.
  ms::Source SourceOf(const Block& b) const;
  ms::StreamOptions StreamOptions() const;
  // The order of a chunk's messages from its message indexes (Block::index_length > 0).
  Result<Block::Order> IndexOrder(const Block& b);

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
  // The records of a chunk, streamed: schemas and channels are taken, messages counted, the
  // chunk's time range, channels and order found. `raw_crc`: the data section's running CRC.
  Status TakeChunk(Block* b, uint64_t* messages, uint32_t* raw_crc);
  // Only the Schema records of a chunk.
  Status TakeSchemas(const Block& b);
  Status AddSchema(Cursor c, uint64_t at);
  Status AddChannel(Cursor c, uint64_t at);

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
  std::vector<uint8_t> window_;  // scan buffer
  std::unique_ptr<ms::ChunkStream> stream_;  // reads the chunks while the file is opened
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
  stream_.reset();
  window_at_ = window_len_ = 0;
}

ms::Source File::SourceOf(const Block& b) const {
  ms::Source s;
  s.fd = fd_;
  s.path = &path_;
  s.file_size = size_;
  s.offset = b.offset;
  s.length = b.length;
  s.chunk = b.chunk;
  return s;
}

ms::StreamOptions File::StreamOptions() const {
  ms::StreamOptions o;
  o.max_record_bytes = opt_.max_record_bytes;
  o.budget = opt_.max_held_chunk_bytes;
  o.check_crc = opt_.check_crc;
  return o;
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
      c.U64();  // compressed_size
      b.declared = c.U64();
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
        b.index_at = chunk_end;
        b.index_length = index_length;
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
  for (Block& b : chunks) {
    if (b.channels_known) continue;
    b.channels.clear();
    uint64_t messages = 0;
    HEED_RETURN_IF_ERROR(TakeChunk(&b, &messages, nullptr));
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
      HEED_RETURN_IF_ERROR(TakeSchemas(*b));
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

Result<Block::Order> File::IndexOrder(const Block& b) {
  if (b.index_length > opt_.max_record_bytes || b.index_at > size_ ||
      b.index_length > size_ - b.index_at) {
    return Err(b.index_at, "message indexes run past the file or exceed max_record_bytes");
  }
  std::vector<uint8_t> buf;
  HEED_RETURN_IF_ERROR(ReadAt(b.index_at, b.index_length, &buf));
  std::vector<std::pair<uint64_t, int64_t>> entries;  // offset in the records, log time
  for (uint64_t pos = 0; pos + mf::kRecordHeaderBytes <= b.index_length;) {
    const uint8_t op = buf[pos];
    const uint64_t len = mf::LoadU64(buf.data() + pos + 1);
    if (len > b.index_length - pos - mf::kRecordHeaderBytes) break;  // checked at open
    if (op == mf::kMessageIndex) {
      Cursor c(buf.data() + pos + mf::kRecordHeaderBytes, len);
      c.U16();
      Cursor e = c.Sub32();
      while (!e.bad() && e.left() >= 16) {
        const int64_t t = static_cast<int64_t>(e.U64());
        entries.emplace_back(e.U64(), t);
      }
    }
    pos += mf::kRecordHeaderBytes + len;
  }
  std::sort(entries.begin(), entries.end());
  for (size_t i = 1; i < entries.size(); ++i) {
    if (entries[i].second < entries[i - 1].second) return Block::Order::kUnsorted;
  }
  return Block::Order::kSorted;
}

Status File::TakeChunk(Block* b, uint64_t* messages, uint32_t* raw_crc) {
  if (!stream_) stream_ = std::make_unique<ms::ChunkStream>();
  ms::ChunkStream& s = *stream_;
  HEED_RETURN_IF_ERROR(s.Open(SourceOf(*b), StreamOptions(), /*keep=*/false, raw_crc));
  std::set<uint16_t> channels(b->channels.begin(), b->channels.end());
  bool first = true, sorted = true;
  int64_t last = 0;
  ms::Record r;
  for (bool done = false;;) {
    HEED_RETURN_IF_ERROR(s.Next(&r, &done));
    if (done) break;
    Cursor c(r.content, r.length);
    if (r.op == mf::kSchema) {
      HEED_RETURN_IF_ERROR(AddSchema(c, b->offset));
    } else if (r.op == mf::kChannel) {
      HEED_RETURN_IF_ERROR(AddChannel(c, b->offset));
    } else if (r.op == mf::kMessage) {
      if (r.length < mf::kMessagePrefixBytes) return s.Err("Message record too short");
      const uint16_t ch = mf::LoadU16(r.content);
      const int64_t t = static_cast<int64_t>(mf::LoadU64(r.content + 6));
      stats_[ch].Add(t);
      ++*messages;
      channels.insert(ch);
      if (first || t < b->start_ns) b->start_ns = t;
      if (first || t > b->end_ns) b->end_ns = t;
      if (!first && t < last) sorted = false;
      last = t;
      first = false;
    }
  }
  b->channels.assign(channels.begin(), channels.end());
  b->channels_known = true;
  b->declared = s.declared();
  b->order = sorted ? Block::Order::kSorted : Block::Order::kUnsorted;
  s.Shrink(ms::kWindowBytes + ms::kInputBytes);
  return Status::Ok();
}

Status File::TakeSchemas(const Block& b) {
  if (!stream_) stream_ = std::make_unique<ms::ChunkStream>();
  ms::ChunkStream& s = *stream_;
  HEED_RETURN_IF_ERROR(s.Open(SourceOf(b), StreamOptions(), /*keep=*/false));
  ms::Record r;
  for (bool done = false;;) {
    HEED_RETURN_IF_ERROR(s.Next(&r, &done));
    if (done) break;
    if (r.op == mf::kSchema) HEED_RETURN_IF_ERROR(AddSchema(Cursor(r.content, r.length), b.offset));
  }
  s.Shrink(ms::kWindowBytes + ms::kInputBytes);
  return Status::Ok();
}

Status File::Scan(uint64_t end, bool closed, uint32_t index, std::vector<Block>* blocks) {
  uint64_t pos = sizeof(mf::kMagic);
  uint32_t crc = opt_.check_crc ? mf::Crc32(0, mf::kMagic, sizeof(mf::kMagic)) : 0;
  std::optional<Block> run;
  int64_t run_last = 0;  // log time of the run's last message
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
      // Decompressed (streamed) and checked now: the scan counts the chunk's messages.
      HEED_RETURN_IF_ERROR(TakeChunk(&b, &messages, opt_.check_crc ? &crc : nullptr));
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
          run->order = Block::Order::kSorted;
        }
        const uint16_t ch = mf::LoadU16(c.here());
        const int64_t t = static_cast<int64_t>(mf::LoadU64(c.here() + 6));
        if (run->length > 0 && t < run_last) run->order = Block::Order::kUnsorted;
        run_last = t;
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
  // A block being read: streamed (its messages in log-time order: one message at a time)
  // or held whole (the entries of its wanted messages sorted by log time).
  struct Loaded {
    Block* block = nullptr;
    ms::ChunkStream stream;
    bool streaming = false;
    struct Entry {
      int64_t t;
      uint64_t off;  // of the message data in the records
      uint64_t len;
      uint32_t topic;
    };
    std::vector<Entry> entries;  // held whole
    size_t next = 0;
    ms::Held entries_held;  // entries' bytes, counted in the budget
    Entry head{};           // streamed: the current message
    const uint8_t* head_data = nullptr;
    bool has_head = false;
    const Entry& Head() const { return streaming ? head : entries[next]; }
    const uint8_t* Data() const { return streaming ? head_data : stream.data() + entries[next].off; }
    bool Empty() const { return streaming ? !has_head : next >= entries.size(); }
    void FreeIfLarge() {
      stream.Shrink(ms::kWindowBytes + ms::kInputBytes);
      if (entries.capacity() * sizeof(Entry) > (8u << 20)) {
        std::vector<Entry>().swap(entries);
        entries_held.Set(0, UINT64_MAX);
      }
    }
  };
  // The block held whole (entries sorted by log time); *over_budget when it could not be
  // held within max_held_chunk_bytes (a stream may still read it).
  Status Fill(Loaded* l, const std::vector<int32_t>& want, bool* over_budget);
  // Streamed: the first wanted message (none: Empty()).
  Status StartStream(Loaded* l, const std::vector<int32_t>& want);
  Status Advance(Loaded* l, const std::vector<int32_t>& want);
  // Reads the block once to find whether its messages are in log-time order.
  Status FindOrder(Loaded* l);
  // Opens the block the merge needs next, streamed or held whole (see the top of the file).
  Status Start(Loaded* l, const std::vector<int32_t>& want);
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
  // Blocks whose time ranges meet another's (by start: one meets an earlier block when it
  // starts before the latest end so far, a later one when the next block starts before its end).
  int64_t latest_end = INT64_MIN;
  for (size_t i = 0; i < blocks_.size(); ++i) {
    Block& b = blocks_[i];
    b.overlaps = (i > 0 && b.start_ns <= latest_end) ||
                 (i + 1 < blocks_.size() && blocks_[i + 1].start_ns <= b.end_ns);
    latest_end = std::max(latest_end, b.end_ns);
  }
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
      for (Block& b : blocks_) {
        bool has = !b.channels_known;
        for (uint16_t ch : b.channels) has = has || want[b.file][ch] >= 0;
        if (!has) continue;
        l.block = &b;
        bool over_budget = false;
        st = Fill(&l, want[b.file], &over_budget);
        if (!st.ok() || !l.entries.empty()) break;
      }
      if (st.ok()) {
        for (size_t i = 0; i < l.entries.size() && i < 1000; ++i) {
          samples.emplace_back(l.stream.data() + l.entries[i].off, l.entries[i].len);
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

Status McapRecording::Fill(Loaded* l, const std::vector<int32_t>& want, bool* over_budget) {
  Block& b = *l->block;
  File& f = *files_[b.file];
  const uint64_t budget = opt_.max_held_chunk_bytes;
  *over_budget = false;
  l->streaming = false;
  l->entries.clear();
  l->next = 0;
  ms::ChunkStream& s = l->stream;
  auto fail = [&](Status st) {
    *over_budget = s.over_budget();
    return st;
  };
  Status st = s.Open(f.SourceOf(b), f.StreamOptions(), /*keep=*/true);
  if (!st.ok()) return fail(st);
  bool sorted = true, all_sorted = true, any = false;
  int64_t last = 0;
  ms::Record r;
  for (bool done = false;;) {
    st = s.Next(&r, &done);
    if (!st.ok()) return fail(st);
    if (done) break;
    if (r.op != mf::kMessage) continue;
    if (r.length < mf::kMessagePrefixBytes) return s.Err("Message record too short", r.pos);
    const uint16_t ch = mf::LoadU16(r.content);
    const int32_t topic = want[ch];
    if (topic == -1) {
      return s.Err(fmt::format("message on channel {}, which no Channel record defines", ch),
                   r.pos);
    }
    const int64_t t = static_cast<int64_t>(mf::LoadU64(r.content + 6));
    if (any && t < last) all_sorted = false;
    last = t;
    any = true;
    if (topic < 0) continue;
    if (!l->entries.empty() && t < l->entries.back().t) sorted = false;
    if (l->entries.size() == l->entries.capacity()) {
      const size_t cap = std::max<size_t>(1024, 2 * l->entries.capacity());
      if (!l->entries_held.Set(cap * sizeof(Loaded::Entry), budget)) {
        *over_budget = true;
        return s.Err(fmt::format("the index of its messages needs {} bytes, which would pass "
                                 "max_held_chunk_bytes {} (raise it with --max-chunk-mib)",
                                 cap * sizeof(Loaded::Entry), budget));
      }
      l->entries.reserve(cap);
    }
    l->entries.push_back({t, r.pos + mf::kRecordHeaderBytes + mf::kMessagePrefixBytes,
                          r.length - mf::kMessagePrefixBytes, static_cast<uint32_t>(topic)});
  }
  b.order = all_sorted ? Block::Order::kSorted : Block::Order::kUnsorted;
  if (!sorted) {
    std::stable_sort(l->entries.begin(), l->entries.end(),
                     [](const Loaded::Entry& x, const Loaded::Entry& y) { return x.t < y.t; });
  }
  return Status::Ok();
}

Status McapRecording::Advance(Loaded* l, const std::vector<int32_t>& want) {
  ms::ChunkStream& s = l->stream;
  const int64_t before = l->has_head ? l->head.t : INT64_MIN;
  l->has_head = false;
  ms::Record r;
  for (bool done = false;;) {
    HEED_RETURN_IF_ERROR(s.Next(&r, &done));
    if (done) return Status::Ok();
    if (r.op != mf::kMessage) continue;
    if (r.length < mf::kMessagePrefixBytes) return s.Err("Message record too short", r.pos);
    const uint16_t ch = mf::LoadU16(r.content);
    const int32_t topic = want[ch];
    if (topic == -1) {
      return s.Err(fmt::format("message on channel {}, which no Channel record defines", ch),
                   r.pos);
    }
    if (topic < 0) continue;
    const int64_t t = static_cast<int64_t>(mf::LoadU64(r.content + 6));
    if (t < before) {
      return s.Err(fmt::format("message at byte {} of the records goes back in log time, which a "
                               "first read did not find (file changed while read?)", r.pos),
                   r.pos);
    }
    l->head = {t, r.pos + mf::kRecordHeaderBytes + mf::kMessagePrefixBytes,
               r.length - mf::kMessagePrefixBytes, static_cast<uint32_t>(topic)};
    l->head_data = r.content + mf::kMessagePrefixBytes;
    l->has_head = true;
    return Status::Ok();
  }
}

Status McapRecording::StartStream(Loaded* l, const std::vector<int32_t>& want) {
  File& f = *files_[l->block->file];
  l->streaming = true;
  l->has_head = false;
  l->entries.clear();
  l->next = 0;
  HEED_RETURN_IF_ERROR(l->stream.Open(f.SourceOf(*l->block), f.StreamOptions(), /*keep=*/false));
  return Advance(l, want);
}

Status McapRecording::FindOrder(Loaded* l) {
  Block& b = *l->block;
  File& f = *files_[b.file];
  if (b.chunk && b.index_length > 0) {
    auto order = f.IndexOrder(b);
    if (!order.ok()) return order.status();
    b.order = *order;
    return Status::Ok();
  }
  ms::ChunkStream& s = l->stream;
  HEED_RETURN_IF_ERROR(s.Open(f.SourceOf(b), f.StreamOptions(), /*keep=*/false));
  bool any = false, sorted = true;
  int64_t last = 0;
  ms::Record r;
  for (bool done = false;;) {
    HEED_RETURN_IF_ERROR(s.Next(&r, &done));
    if (done) break;
    if (r.op != mf::kMessage) continue;
    if (r.length < mf::kMessagePrefixBytes) return s.Err("Message record too short", r.pos);
    const int64_t t = static_cast<int64_t>(mf::LoadU64(r.content + 6));
    if (any && t < last) sorted = false;
    last = t;
    any = true;
  }
  b.order = sorted ? Block::Order::kSorted : Block::Order::kUnsorted;
  return Status::Ok();
}

Status McapRecording::Start(Loaded* l, const std::vector<int32_t>& want) {
  Block& b = *l->block;
  if (b.order == Block::Order::kUnknown) {
    // A chunk of an indexed file alone in its time (the usual case) is held whole when small
    // against the budget left (as fast as it gets); else its order decides.
    const uint64_t budget = opt_.max_held_chunk_bytes;
    const uint64_t others = ms::Held::Total() - l->stream.held() - l->entries_held.bytes();
    const uint64_t left = others < budget ? budget - others : 0;
    const uint64_t size = b.chunk ? b.declared : b.length;
    if (!b.overlaps && size <= std::min(kHoldWholeBytes, left / 2)) {
      bool over_budget = false;
      const Status st = Fill(l, want, &over_budget);
      if (st.ok() || !over_budget) return st;
      l->entries.clear();
      l->FreeIfLarge();
    }
    HEED_RETURN_IF_ERROR(FindOrder(l));
  }
  if (b.order == Block::Order::kSorted) return StartStream(l, want);
  bool over_budget = false;
  return Fill(l, want, &over_budget);  // out of order: held whole, or the budget's error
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
    const auto& x = a->Head();
    const auto& y = b->Head();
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
           (heap.empty() || blocks_[next].start_ns <= heap.top()->Head().t)) {
      Block& b = blocks_[next++];
      if (!relevant(b)) continue;
      std::unique_ptr<Loaded> l;
      if (!pool.empty()) {
        l = std::move(pool.back());
        pool.pop_back();
      } else {
        l = std::make_unique<Loaded>();
      }
      l->block = &b;
      HEED_RETURN_IF_ERROR(Start(l.get(), want[b.file]));
      if (l->Empty()) {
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
    const Loaded::Entry& e = top->Head();
    RawMessage m;
    m.topic = e.topic;
    m.log_time_ns = e.t;
    const uint8_t* data = top->Data();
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
    if (top->streaming) {
      HEED_RETURN_IF_ERROR(Advance(top, want[top->block->file]));
    } else {
      ++top->next;
    }
    if (!top->Empty()) {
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
