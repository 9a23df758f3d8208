// ROS 1 bag v2.0 reader (http://wiki.ros.org/Bags/Format/2.0).
//
// A record is: uint32 header_len, header (fields: uint32 len, "name=value"), uint32 data_len,
// data. Top level: the bag header record (index_pos, conn_count, chunk_count), chunk records
// (each followed by one index data record per connection in it), and at index_pos the
// connection records and one chunk info record per chunk. Inside a chunk: connection and
// message data records.
//
// Opening reads the index (connections, chunk infos, chunk headers and the index data records,
// for per-topic counts and time spans) or, without one, scans every record once. Reading
// merges the chunks in log-time order: chunks are taken in order of their start time and a
// chunk is decompressed only when the merge front reaches its start time and released when it
// is exhausted, so at most the chunks whose [start, end] time range contains the front are in
// memory at once (one or two for a bag recorded in time order), never the whole file.
#include "heed/recording/bag.h"

#include <bzlib.h>
#include <fcntl.h>
#include <lz4frame.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <string_view>
#include <unordered_map>
#include <utility>

namespace heed::recording {
namespace {

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
enum Op : uint8_t {
  kOpMsgData = 0x02,
  kOpBagHeader = 0x03,
  kOpIndexData = 0x04,
  kOpChunk = 0x05,
  kOpChunkInfo = 0x06,
  kOpConnection = 0x07,
};
enum class Compression : uint8_t { kNone, kBz2, kLz4 };

uint32_t Le32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
uint64_t Le64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}
// ROS time {uint32 sec, uint32 nsec} as nanoseconds.
int64_t TimeNs(const uint8_t* p) {
  return static_cast<int64_t>(Le32(p)) * 1000000000 + static_cast<int64_t>(Le32(p + 4));
}

// XXH32 (the LZ4 frame's content checksum), here because liblz4's own check runs at a third of
// this speed and was a quarter of the CPU time of reading an lz4 bag.
uint32_t Rotl(uint32_t x, int r) { return (x << r) | (x >> (32 - r)); }
uint32_t Xxh32(const uint8_t* p, size_t n, uint32_t seed) {
  constexpr uint32_t k1 = 0x9E3779B1u, k2 = 0x85EBCA77u, k3 = 0xC2B2AE3Du, k4 = 0x27D4EB2Fu,
                     k5 = 0x165667B1u;
  const uint8_t* end = p + n;
  uint32_t h;
  if (n >= 16) {
    uint32_t v1 = seed + k1 + k2, v2 = seed + k2, v3 = seed, v4 = seed - k1;
    for (; end - p >= 16; p += 16) {
      v1 = Rotl(v1 + Le32(p) * k2, 13) * k1;
      v2 = Rotl(v2 + Le32(p + 4) * k2, 13) * k1;
      v3 = Rotl(v3 + Le32(p + 8) * k2, 13) * k1;
      v4 = Rotl(v4 + Le32(p + 12) * k2, 13) * k1;
    }
    h = Rotl(v1, 1) + Rotl(v2, 7) + Rotl(v3, 12) + Rotl(v4, 18);
  } else {
    h = seed + k5;
  }
  h += static_cast<uint32_t>(n);
  for (; end - p >= 4; p += 4) h = Rotl(h + Le32(p) * k3, 17) * k4;
  for (; p < end; ++p) h = Rotl(h + *p * k5, 11) * k1;
  h ^= h >> 15;
  h *= k2;
  h ^= h >> 13;
  h *= k3;
  h ^= h >> 16;
  return h;
}

// Calls f(name, value) for each header field; false when the fields do not tile the header.
template <typename F>
bool ForEachField(const uint8_t* h, size_t n, F&& f) {
  size_t p = 0;
  while (p < n) {
    if (n - p < 4) return false;
    const uint32_t len = Le32(h + p);
    p += 4;
    if (len > n - p) return false;
    const char* s = reinterpret_cast<const char*>(h + p);
    const void* eq = std::memchr(s, '=', len);
    if (eq == nullptr) return false;
    const size_t name_len = static_cast<const char*>(eq) - s;
    f(std::string_view(s, name_len), std::string_view(s + name_len + 1, len - name_len - 1));
    p += len;
  }
  return true;
}

// The fields of one record header the reader uses.
struct Fields {
  int op = -1;
  std::string_view topic, compression;
  uint32_t conn = 0, size = 0, count = 0, ver = 0, chunk_count = 0, conn_count = 0;
  bool has_conn = false, has_size = false, has_count = false, has_time = false;
  bool has_index_pos = false, has_chunk_pos = false, has_compression = false;
  int64_t time_ns = 0, start_ns = 0, end_ns = 0;
  uint64_t index_pos = 0, chunk_pos = 0;
};

// Parses a header; empty string = ok, else the problem.
std::string ParseFields(const uint8_t* h, size_t n, Fields* out) {
  std::string bad;
  auto want = [&bad](std::string_view name, std::string_view v, size_t size) {
    if (v.size() != size && bad.empty()) {
      bad = "header field '" + std::string(name) + "' has " + std::to_string(v.size()) +
            " bytes, expected " + std::to_string(size);
    }
    return v.size() == size;
  };
  auto u8 = [](std::string_view v) { return reinterpret_cast<const uint8_t*>(v.data()); };
  const bool ok = ForEachField(h, n, [&](std::string_view name, std::string_view v) {
    if (name == "op") {
      if (want(name, v, 1)) out->op = static_cast<uint8_t>(v[0]);
    } else if (name == "conn") {
      if (want(name, v, 4)) out->conn = Le32(u8(v)), out->has_conn = true;
    } else if (name == "time") {
      if (want(name, v, 8)) out->time_ns = TimeNs(u8(v)), out->has_time = true;
    } else if (name == "topic") {
      out->topic = v;
    } else if (name == "compression") {
      out->compression = v, out->has_compression = true;
    } else if (name == "size") {
      if (want(name, v, 4)) out->size = Le32(u8(v)), out->has_size = true;
    } else if (name == "count") {
      if (want(name, v, 4)) out->count = Le32(u8(v)), out->has_count = true;
    } else if (name == "ver") {
      if (want(name, v, 4)) out->ver = Le32(u8(v));
    } else if (name == "index_pos") {
      if (want(name, v, 8)) out->index_pos = Le64(u8(v)), out->has_index_pos = true;
    } else if (name == "conn_count") {
      if (want(name, v, 4)) out->conn_count = Le32(u8(v));
    } else if (name == "chunk_count") {
      if (want(name, v, 4)) out->chunk_count = Le32(u8(v));
    } else if (name == "chunk_pos") {
      if (want(name, v, 8)) out->chunk_pos = Le64(u8(v)), out->has_chunk_pos = true;
    } else if (name == "start_time") {
      if (want(name, v, 8)) out->start_ns = TimeNs(u8(v));
    } else if (name == "end_time") {
      if (want(name, v, 8)) out->end_ns = TimeNs(u8(v));
    }
  });
  if (!ok) return "malformed record header (its fields overrun it)";
  if (!bad.empty()) return bad;
  if (out->op < 0) return "record header without an 'op' field";
  return {};
}

struct Connection {
  uint32_t id = 0;
  std::string topic, type, md5sum, definition;
};

// Reads the connection header (the data of a connection record).
std::string ParseConnection(uint32_t id, std::string_view record_topic, const uint8_t* d,
                            size_t n, Connection* c) {
  c->id = id;
  c->topic = std::string(record_topic);
  const bool ok = ForEachField(d, n, [c](std::string_view name, std::string_view v) {
    if (name == "type") c->type = std::string(v);
    if (name == "md5sum") c->md5sum = std::string(v);
    if (name == "message_definition") c->definition = std::string(v);
    if (name == "topic" && c->topic.empty()) c->topic = std::string(v);
  });
  if (!ok) return "malformed connection header";
  if (c->type.empty()) return "connection " + std::to_string(id) + " without a 'type'";
  return {};
}

struct Chunk {
  uint32_t number = 0;     // 0-based, in file order
  uint64_t pos = 0;        // the chunk record
  uint64_t data_pos = 0;   // its (compressed) data
  uint64_t data_len = 0;   // bytes of data to read (a cut uncompressed chunk: what is there)
  uint32_t size = 0;       // uncompressed size (a cut uncompressed chunk: data_len)
  Compression compression = Compression::kNone;
  bool cut = false;        // an uncompressed chunk cut short: parse its complete records only
  int64_t start_ns = 0, end_ns = 0;
  std::vector<std::pair<uint32_t, uint32_t>> conn_counts;  // (connection, messages)
};

// One message of a decompressed chunk.
struct Entry {
  int64_t time_ns;
  uint32_t offset;  // of the message data within the chunk
  uint32_t length;
  uint32_t topic;
};

struct LoadedChunk {
  const Chunk* chunk = nullptr;
  std::vector<uint8_t> data;
  std::vector<Entry> entries;
  size_t next = 0;
};

class File {
 public:
  File() = default;
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  ~File() {
    if (fd_ >= 0) ::close(fd_);
  }
  Status Open(const std::string& path) {
    path_ = path;
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) return IoError(path + ": cannot open: " + std::strerror(errno));
    struct stat st;
    if (::fstat(fd_, &st) != 0) return IoError(path + ": cannot stat: " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) return InvalidInput(path + ": not a regular file");
    size_ = static_cast<uint64_t>(st.st_size);
    return Status::Ok();
  }
  uint64_t size() const { return size_; }
  // Reads exactly n bytes at off (the caller has checked off + n <= size()).
  Status ReadAt(uint64_t off, size_t n, uint8_t* dst) const {
    size_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd_, dst + done, n - done, static_cast<off_t>(off + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        return IoError(path_ + ": byte " + std::to_string(off + done) + ": read failed: " +
                       (r < 0 ? std::strerror(errno) : "unexpected end of file"));
      }
      done += static_cast<size_t>(r);
    }
    return Status::Ok();
  }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

// A top-level record's header (read) and where its data is (not read).
struct RecordHead {
  uint64_t pos = 0;
  std::vector<uint8_t> header;
  Fields fields;
  uint64_t data_pos = 0;
  uint64_t data_len = 0;
  uint64_t end = 0;      // the next record
  bool cut = false;      // the record runs past the end of the file (data_len as declared)
};

class BagRecording final : public Recording {
 public:
  BagRecording(std::string path, BagReaderOptions options)
      : path_(std::move(path)), options_(options) {}
  ~BagRecording() override {
    if (lz4_ != nullptr) LZ4F_freeDecompressionContext(lz4_);
  }

  Status Open();
  const std::string& path() const override { return path_; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }
  Result<ReadSummary> Read(const std::vector<bool>& selected, const MessageSink& sink) override;

 private:
  Status Err(uint64_t off, const std::string& what) const {
    return InvalidInput(path_ + ": byte " + std::to_string(off) + ": " + what);
  }
  Status ChunkErr(const Chunk& c, const std::string& what) const {
    return InvalidInput(path_ + ": chunk " + std::to_string(c.number) + " at byte " +
                        std::to_string(c.pos) + ": " + what);
  }
  // Reads the record header at pos. allow_cut: a record running past the end of the file is
  // returned with cut = true instead of an error (scanning).
  Status ReadHead(uint64_t pos, bool allow_cut, RecordHead* r) const;
  Status ReadData(const RecordHead& r, std::vector<uint8_t>* out) const;
  Status ReadIndex();
  // index_pos beyond the end of the file: the bag was cut short (at its end at least).
  Status Scan(const std::string& reason, bool cut_short);
  Status AddConnection(Connection c);
  Status ChunkFromHead(const RecordHead& r, uint32_t number, bool allow_cut, Chunk* c) const;
  // Decompresses a chunk into out->data.
  Status LoadChunk(const Chunk& c, LoadedChunk* out);
  // Walks the records of a loaded chunk: each message (conn, time, offset, length) to on_msg,
  // each connection record to on_conn. Stops quietly at an incomplete record when the chunk
  // is cut.
  template <typename OnMsg, typename OnConn>
  Status WalkChunk(const Chunk& c, const std::vector<uint8_t>& d, OnMsg&& on_msg,
                   OnConn&& on_conn, size_t* end = nullptr) const;
  struct ConnStats {
    uint64_t count = 0;
    int64_t first_ns = 0, last_ns = 0;
    void Add(uint64_t n, int64_t first, int64_t last) {
      if (n == 0) return;
      if (count == 0 || first < first_ns) first_ns = first;
      if (count == 0 || last > last_ns) last_ns = last;
      count += n;
    }
  };
  void BuildTopics(const std::map<uint32_t, ConnStats>& stats);

  std::string path_;
  BagReaderOptions options_;
  File file_;
  std::vector<TopicInfo> topics_;
  std::vector<std::string> warnings_;
  std::map<uint32_t, Connection> connections_;
  std::unordered_map<uint32_t, int32_t> conn_topic_;  // connection -> topic, -1: skipped
  std::vector<Chunk> chunks_;
  uint64_t chunk_records_start_ = 0;  // first record after the bag header
  LZ4F_dctx* lz4_ = nullptr;
  std::vector<std::unique_ptr<LoadedChunk>> pool_;  // released chunks, buffers reused
};

Status BagRecording::ReadHead(uint64_t pos, bool allow_cut, RecordHead* r) const {
  const uint64_t size = file_.size();
  r->pos = pos;
  r->cut = false;
  r->fields = Fields{};
  uint8_t len4[4];
  if (pos > size || size - pos < 4) {
    if (allow_cut) return r->cut = true, Status::Ok();
    return Err(pos, "record header length runs past the end of the file (" +
                        std::to_string(size) + " bytes)");
  }
  HEED_RETURN_IF_ERROR(file_.ReadAt(pos, 4, len4));
  const uint64_t hlen = Le32(len4);
  if (hlen > options_.max_record_bytes) {
    return Err(pos, "record header length " + std::to_string(hlen) + " exceeds the limit of " +
                        std::to_string(options_.max_record_bytes) + " bytes");
  }
  if (size - pos - 4 < hlen + 4) {
    if (allow_cut) return r->cut = true, Status::Ok();
    return Err(pos, "record header length " + std::to_string(hlen) +
                        " runs past the end of the file (" + std::to_string(size) + " bytes)");
  }
  r->header.resize(hlen);
  HEED_RETURN_IF_ERROR(file_.ReadAt(pos + 4, hlen, r->header.data()));
  HEED_RETURN_IF_ERROR(file_.ReadAt(pos + 4 + hlen, 4, len4));
  r->data_len = Le32(len4);
  r->data_pos = pos + 8 + hlen;
  r->end = r->data_pos + r->data_len;
  const std::string bad = ParseFields(r->header.data(), r->header.size(), &r->fields);
  if (!bad.empty()) return Err(pos, bad);
  if (r->data_len > options_.max_record_bytes) {
    return Err(pos, "record data length " + std::to_string(r->data_len) +
                        " exceeds the limit of " + std::to_string(options_.max_record_bytes) +
                        " bytes");
  }
  if (r->end > size) {
    if (allow_cut) return r->cut = true, Status::Ok();
    return Err(pos, "record data length " + std::to_string(r->data_len) +
                        " runs past the end of the file (" + std::to_string(size) + " bytes)");
  }
  return Status::Ok();
}

Status BagRecording::ReadData(const RecordHead& r, std::vector<uint8_t>* out) const {
  out->resize(r.data_len);
  return file_.ReadAt(r.data_pos, r.data_len, out->data());
}

Status BagRecording::AddConnection(Connection c) {
  auto it = connections_.find(c.id);
  if (it == connections_.end()) connections_.emplace(c.id, std::move(c));
  return Status::Ok();
}

Status BagRecording::ChunkFromHead(const RecordHead& r, uint32_t number, bool allow_cut,
                                   Chunk* c) const {
  const Fields& f = r.fields;
  c->number = number;
  c->pos = r.pos;
  c->data_pos = r.data_pos;
  c->data_len = r.data_len;
  auto err = [&](const std::string& what) { return ChunkErr(*c, what); };
  if (f.op != kOpChunk) return err("expected a chunk record, found op " + std::to_string(f.op));
  if (!f.has_compression || !f.has_size) return err("chunk header without compression/size");
  if (f.compression == "none") {
    c->compression = Compression::kNone;
  } else if (f.compression == "bz2") {
    c->compression = Compression::kBz2;
  } else if (f.compression == "lz4") {
    c->compression = Compression::kLz4;
  } else {
    return err("unknown compression '" + std::string(f.compression) +
               "' (none, bz2 and lz4 are readable)");
  }
  c->size = f.size;
  if (f.size > options_.max_record_bytes) {
    return err("uncompressed size " + std::to_string(f.size) + " exceeds the limit of " +
               std::to_string(options_.max_record_bytes) + " bytes");
  }
  if (c->compression == Compression::kNone && !r.cut && r.data_len != f.size) {
    return err("uncompressed chunk of " + std::to_string(r.data_len) + " bytes says size " +
               std::to_string(f.size));
  }
  if (r.cut || (allow_cut && r.data_len == 0 && f.size == 0)) {
    // Cut short, or never closed (the writer fills in the sizes last): an uncompressed chunk
    // gives the complete records that are there.
    if (c->compression != Compression::kNone) return err("compressed chunk cut short");
    c->cut = true;
    c->data_len = std::min<uint64_t>(file_.size() - r.data_pos, options_.max_record_bytes);
    c->size = static_cast<uint32_t>(c->data_len);
  }
  return Status::Ok();
}

Status BagRecording::LoadChunk(const Chunk& c, LoadedChunk* out) {
  out->chunk = &c;
  out->entries.clear();
  out->next = 0;
  if (c.compression == Compression::kNone) {
    out->data.resize(c.data_len);
    return file_.ReadAt(c.data_pos, c.data_len, out->data.data());
  }
  std::vector<uint8_t> packed(c.data_len);
  HEED_RETURN_IF_ERROR(file_.ReadAt(c.data_pos, c.data_len, packed.data()));
  out->data.resize(c.size);
  if (c.compression == Compression::kBz2) {
    unsigned int n = c.size;
    const int rc = BZ2_bzBuffToBuffDecompress(
        reinterpret_cast<char*>(out->data.data()), &n, reinterpret_cast<char*>(packed.data()),
        static_cast<unsigned int>(packed.size()), 0, 0);
    if (rc == BZ_OUTBUFF_FULL) {
      return ChunkErr(c, "bz2 data decompress to more than the chunk size " +
                             std::to_string(c.size));
    }
    if (rc != BZ_OK) return ChunkErr(c, "corrupt bz2 data (libbz2 error " + std::to_string(rc) + ")");
    if (n != c.size) {
      return ChunkErr(c, "bz2 data decompress to " + std::to_string(n) +
                             " bytes, the chunk says " + std::to_string(c.size));
    }
    return Status::Ok();
  }
  // lz4: ROS's roslz4 stream is the standard LZ4 frame format.
  if (lz4_ == nullptr) {
    if (LZ4F_isError(LZ4F_createDecompressionContext(&lz4_, LZ4F_VERSION))) {
      lz4_ = nullptr;
      return ChunkErr(c, "cannot create an lz4 decompression context");
    }
  }
  LZ4F_resetDecompressionContext(lz4_);
  // The whole frame goes into one buffer: earlier output stays in place (no copies into the
  // context's own window). The content checksum is verified below (Xxh32).
  LZ4F_decompressOptions_t lz4_options;
  std::memset(&lz4_options, 0, sizeof(lz4_options));
  lz4_options.stableDst = 1;
  lz4_options.skipChecksums = 1;
  if (packed.size() < 7 || Le32(packed.data()) != 0x184D2204u) {
    return ChunkErr(c, "lz4 data without the LZ4 frame magic number");
  }
  const bool content_checksum = (packed[4] & 0x04) != 0;
  size_t in_pos = 0, out_pos = 0;
  while (true) {
    size_t in_n = packed.size() - in_pos, out_n = out->data.size() - out_pos;
    const size_t rc = LZ4F_decompress(lz4_, out->data.data() + out_pos, &out_n,
                                      packed.data() + in_pos, &in_n, &lz4_options);
    if (LZ4F_isError(rc)) {
      return ChunkErr(c, std::string("corrupt lz4 data (") + LZ4F_getErrorName(rc) + ")");
    }
    in_pos += in_n;
    out_pos += out_n;
    if (rc == 0) break;  // frame complete
    if (in_n == 0 && out_n == 0) {
      return ChunkErr(c, out_pos == out->data.size()
                             ? "lz4 data decompress to more than the chunk size " +
                                   std::to_string(c.size)
                             : "lz4 frame cut short");
    }
  }
  if (out_pos != c.size) {
    return ChunkErr(c, "lz4 data decompress to " + std::to_string(out_pos) +
                           " bytes, the chunk says " + std::to_string(c.size));
  }
  if (content_checksum && (in_pos < 4 || Le32(packed.data() + in_pos - 4) !=
                                             Xxh32(out->data.data(), out_pos, 0))) {
    return ChunkErr(c, "lz4 content checksum mismatch (corrupt data)");
  }
  return Status::Ok();
}

template <typename OnMsg, typename OnConn>
Status BagRecording::WalkChunk(const Chunk& c, const std::vector<uint8_t>& d, OnMsg&& on_msg,
                               OnConn&& on_conn, size_t* end) const {
  const uint8_t* base = d.data();
  const size_t n = d.size();
  size_t p = 0;
  auto err = [&](size_t at, const std::string& what) {
    return ChunkErr(c, "offset " + std::to_string(at) + " in the chunk: " + what);
  };
  struct SetEnd {
    size_t* end;
    const size_t& p;
    ~SetEnd() {
      if (end != nullptr) *end = p;
    }
  } set_end{end, p};
  while (p < n) {
    if (n - p < 4) return c.cut ? Status::Ok() : err(p, "record cut short");
    const uint64_t hlen = Le32(base + p);
    if (hlen + 8 > n - p) return c.cut ? Status::Ok() : err(p, "record header length " +
                                                               std::to_string(hlen) +
                                                               " runs past the chunk");
    const uint8_t* h = base + p + 4;
    const uint64_t dlen = Le32(h + hlen);
    const uint64_t dpos = p + 8 + hlen;
    if (dlen > n - dpos) return c.cut ? Status::Ok() : err(p, "record data length " +
                                                               std::to_string(dlen) +
                                                               " runs past the chunk");
    // The hot path: message records carry only op, conn and time.
    int op = -1;
    uint32_t conn = 0;
    int64_t time_ns = 0;
    int have = 0;
    const bool ok = ForEachField(h, hlen, [&](std::string_view name, std::string_view v) {
      const auto* u = reinterpret_cast<const uint8_t*>(v.data());
      if (name == "op" && v.size() == 1) op = u[0];
      else if (name == "conn" && v.size() == 4) conn = Le32(u), have |= 1;
      else if (name == "time" && v.size() == 8) time_ns = TimeNs(u), have |= 2;
    });
    if (!ok) return err(p, "malformed record header");
    if (op == kOpMsgData) {
      if (have != 3) return err(p, "message record without conn/time");
      on_msg(conn, time_ns, static_cast<uint32_t>(dpos), static_cast<uint32_t>(dlen));
    } else if (op == kOpConnection) {
      if (!(have & 1)) return err(p, "connection record without conn");
      Fields f;
      ParseFields(h, hlen, &f);
      Connection con;
      const std::string bad = ParseConnection(conn, f.topic, base + dpos, dlen, &con);
      if (!bad.empty()) return err(p, bad);
      HEED_RETURN_IF_ERROR(on_conn(std::move(con)));
    }
    p = dpos + dlen;
  }
  return Status::Ok();
}

Status BagRecording::Open() {
  HEED_RETURN_IF_ERROR(file_.Open(path_));
  if (file_.size() == 0) return InvalidInput(path_ + ": empty file");
  char magic[13] = {};
  const size_t have = std::min<uint64_t>(file_.size(), kMagic.size());
  HEED_RETURN_IF_ERROR(file_.ReadAt(0, have, reinterpret_cast<uint8_t*>(magic)));
  if (have < kMagic.size() || std::string_view(magic, kMagic.size()) != kMagic) {
    if (std::string_view(magic, std::min<size_t>(have, 9)) == "#ROSBAG V") {
      return InvalidInput(path_ + ": byte 0: bag version " +
                          std::string(magic + 9, std::min<size_t>(have - 9, 3)) +
                          " is not supported (only 2.0)");
    }
    return InvalidInput(path_ + ": byte 0: not a ROS bag (no \"#ROSBAG V2.0\" line)");
  }
  RecordHead head;
  HEED_RETURN_IF_ERROR(ReadHead(kMagic.size(), false, &head));
  if (head.fields.op != kOpBagHeader || !head.fields.has_index_pos) {
    return Err(kMagic.size(), "expected the bag header record (op 3 with index_pos)");
  }
  chunk_records_start_ = head.end;
  const uint64_t index_pos = head.fields.index_pos;
  std::string no_index;
  bool index_cut = false;  // the index runs past the end of the file
  if (index_pos == 0) {
    no_index = "no index (the bag was not closed)";
  } else if (index_pos < chunk_records_start_ || index_pos > file_.size()) {
    no_index = "no index (index_pos " + std::to_string(index_pos) + " is outside the file of " +
               std::to_string(file_.size()) + " bytes: cut short?)";
  } else {
    // Read the index; a bag cut inside its index is read by scanning.
    Status s = [&]() -> Status {
      RecordHead r;
      std::vector<uint8_t> data;
      uint64_t pos = index_pos;
      for (uint32_t i = 0; i < head.fields.conn_count; ++i) {
        HEED_RETURN_IF_ERROR(ReadHead(pos, false, &r));
        if (r.fields.op != kOpConnection || !r.fields.has_conn) {
          return Err(pos, "expected connection record " + std::to_string(i) + " of the index");
        }
        HEED_RETURN_IF_ERROR(ReadData(r, &data));
        Connection c;
        const std::string bad =
            ParseConnection(r.fields.conn, r.fields.topic, data.data(), data.size(), &c);
        if (!bad.empty()) return Err(pos, bad);
        HEED_RETURN_IF_ERROR(AddConnection(std::move(c)));
        pos = r.end;
      }
      for (uint32_t i = 0; i < head.fields.chunk_count; ++i) {
        HEED_RETURN_IF_ERROR(ReadHead(pos, false, &r));
        const Fields& f = r.fields;
        if (f.op != kOpChunkInfo || !f.has_chunk_pos || !f.has_count) {
          return Err(pos, "expected chunk info record " + std::to_string(i) + " of the index");
        }
        if (f.ver != 1) return Err(pos, "chunk info version " + std::to_string(f.ver));
        if (static_cast<uint64_t>(f.count) * 8 != r.data_len) {
          return Err(pos, "chunk info of " + std::to_string(f.count) + " connections has " +
                              std::to_string(r.data_len) + " data bytes");
        }
        HEED_RETURN_IF_ERROR(ReadData(r, &data));
        Chunk c;
        c.number = i;
        c.pos = f.chunk_pos;
        c.start_ns = f.start_ns;
        c.end_ns = f.end_ns;
        for (uint32_t k = 0; k < f.count; ++k) {
          c.conn_counts.emplace_back(Le32(&data[8 * k]), Le32(&data[8 * k + 4]));
        }
        chunks_.push_back(std::move(c));
        pos = r.end;
      }
      return Status::Ok();
    }();
    if (!s.ok()) {
      index_cut = s.message().find("past the end of the file") != std::string::npos;
      no_index = "index unreadable (" + s.message().substr(path_.size() + 2) + ")";
      connections_.clear();
      chunks_.clear();
    }
  }
  if (!no_index.empty()) return Scan(no_index, index_cut || index_pos > file_.size());
  return ReadIndex();
}


Status BagRecording::ReadIndex() {
  std::map<uint32_t, ConnStats> stats;
  RecordHead r;
  std::vector<uint8_t> data;
  for (Chunk& c : chunks_) {
    HEED_RETURN_IF_ERROR(ReadHead(c.pos, false, &r));
    const int64_t start_ns = c.start_ns, end_ns = c.end_ns;
    auto conn_counts = std::move(c.conn_counts);
    HEED_RETURN_IF_ERROR(ChunkFromHead(r, c.number, false, &c));
    c.start_ns = start_ns;
    c.end_ns = end_ns;
    c.conn_counts = std::move(conn_counts);
    // The index data records after the chunk: one per connection in it.
    uint64_t pos = r.end;
    for (size_t k = 0; k < c.conn_counts.size(); ++k) {
      RecordHead ix;
      HEED_RETURN_IF_ERROR(ReadHead(pos, false, &ix));
      const Fields& f = ix.fields;
      if (f.op != kOpIndexData || !f.has_conn || !f.has_count) {
        return Err(pos, "expected index data record " + std::to_string(k) + " of chunk " +
                            std::to_string(c.number) + ", found op " + std::to_string(f.op));
      }
      if (f.ver != 1) return Err(pos, "index data version " + std::to_string(f.ver));
      if (static_cast<uint64_t>(f.count) * 12 != ix.data_len) {
        return Err(pos, "index data of " + std::to_string(f.count) + " messages has " +
                            std::to_string(ix.data_len) + " data bytes");
      }
      HEED_RETURN_IF_ERROR(ReadData(ix, &data));
      int64_t first = 0, last = 0;
      for (uint32_t m = 0; m < f.count; ++m) {
        const int64_t t = TimeNs(&data[12 * m]);
        if (m == 0 || t < first) first = t;
        if (m == 0 || t > last) last = t;
      }
      stats[f.conn].Add(f.count, first, last);
      pos = ix.end;
    }
  }
  BuildTopics(stats);
  return Status::Ok();
}

Status BagRecording::Scan(const std::string& reason, bool cut_short) {
  std::map<uint32_t, ConnStats> stats;
  uint64_t pos = chunk_records_start_;
  uint64_t cut_at = 0;
  bool cut = false;
  RecordHead r;
  std::vector<uint8_t> data;
  LoadedChunk loaded;
  while (pos < file_.size()) {
    HEED_RETURN_IF_ERROR(ReadHead(pos, true, &r));
    if (r.cut && r.fields.op != kOpChunk) {
      cut = true;
      cut_at = pos;
      break;
    }
    if (r.fields.op == kOpConnection) {
      if (!r.fields.has_conn) return Err(pos, "connection record without conn");
      HEED_RETURN_IF_ERROR(ReadData(r, &data));
      Connection c;
      const std::string bad =
          ParseConnection(r.fields.conn, r.fields.topic, data.data(), data.size(), &c);
      if (!bad.empty()) return Err(pos, bad);
      HEED_RETURN_IF_ERROR(AddConnection(std::move(c)));
    } else if (r.fields.op == kOpChunk) {
      Chunk c;
      Status s = ChunkFromHead(r, static_cast<uint32_t>(chunks_.size()), true, &c);
      if (!s.ok() && (r.cut || r.data_len == 0)) {  // a compressed chunk cut short or
        // never finished: its messages are lost
        cut = true;
        cut_at = pos;
        break;
      }
      HEED_RETURN_IF_ERROR(s);
      HEED_RETURN_IF_ERROR(LoadChunk(c, &loaded));
      std::map<uint32_t, uint32_t> counts;
      bool any = false;
      size_t end = 0;
      HEED_RETURN_IF_ERROR(WalkChunk(
          c, loaded.data,
          [&](uint32_t conn, int64_t t, uint32_t, uint32_t) {
            if (!any || t < c.start_ns) c.start_ns = t;
            if (!any || t > c.end_ns) c.end_ns = t;
            any = true;
            ++counts[conn];
            stats[conn].Add(1, t, t);
          },
          [&](Connection con) { return AddConnection(std::move(con)); }, &end));
      for (const auto& [conn, n] : counts) c.conn_counts.emplace_back(conn, n);
      if (c.cut) {
        c.data_len = end;
        c.size = static_cast<uint32_t>(end);
        cut = true;
        cut_at = c.data_pos + end;
      }
      if (any) chunks_.push_back(std::move(c));
      if (cut) break;
    }
    pos = r.end;
  }
  if (!cut && cut_short) {
    cut = true;
    cut_at = file_.size();
  }
  warnings_.push_back(reason + ": read by scanning" +
                      (cut ? "; cut at byte " + std::to_string(cut_at) : std::string()));
  BuildTopics(stats);
  return Status::Ok();
}

void BagRecording::BuildTopics(const std::map<uint32_t, ConnStats>& stats) {
  std::map<std::string, int32_t> by_name;
  for (const auto& [id, c] : connections_) {
    auto [it, fresh] = by_name.emplace(c.topic, static_cast<int32_t>(topics_.size()));
    if (fresh) {
      TopicInfo t;
      t.name = c.topic;
      t.type = c.type;
      t.format = WireFormat::kRos1;
      t.definition = c.definition;
      t.md5sum = c.md5sum;
      topics_.push_back(std::move(t));
    }
    TopicInfo& t = topics_[it->second];
    auto st = stats.find(id);
    const uint64_t n = st == stats.end() ? 0 : st->second.count;
    if (t.type != c.type || t.md5sum != c.md5sum) {
      if (n > 0) {
        warnings_.push_back("topic " + t.name + ": connection " + std::to_string(id) +
                            " has type " + c.type + " (md5 " + c.md5sum + "), not " + t.type +
                            ": its " + std::to_string(n) + " messages are skipped");
      }
      conn_topic_[id] = -1;
      continue;
    }
    conn_topic_[id] = it->second;
    if (n == 0) continue;
    if (t.message_count == 0 || st->second.first_ns < t.first_log_time_ns) {
      t.first_log_time_ns = st->second.first_ns;
    }
    if (t.message_count == 0 || st->second.last_ns > t.last_log_time_ns) {
      t.last_log_time_ns = st->second.last_ns;
    }
    t.message_count += n;
  }
  uint64_t orphans = 0;
  for (const auto& [id, st] : stats) {
    if (connections_.count(id) == 0) orphans += st.count;
  }
  if (orphans > 0) {
    warnings_.push_back(std::to_string(orphans) +
                        " messages of connections without a connection record are skipped");
  }
}

Result<ReadSummary> BagRecording::Read(const std::vector<bool>& selected,
                                       const MessageSink& sink) {
  if (!selected.empty() && selected.size() != topics_.size()) {
    return InvalidInput(path_ + ": topic selection has " + std::to_string(selected.size()) +
                        " entries for " + std::to_string(topics_.size()) + " topics");
  }
  // Connection -> topic when selected, else absent.
  std::unordered_map<uint32_t, uint32_t> want;
  for (const auto& [conn, topic] : conn_topic_) {
    if (topic >= 0 && (selected.empty() || selected[topic])) want.emplace(conn, topic);
  }
  std::vector<const Chunk*> order;
  for (const Chunk& c : chunks_) {
    bool any = c.conn_counts.empty();
    for (const auto& [conn, n] : c.conn_counts) any = any || (n > 0 && want.count(conn) > 0);
    if (any) order.push_back(&c);
  }
  std::stable_sort(order.begin(), order.end(), [](const Chunk* a, const Chunk* b) {
    return a->start_ns < b->start_ns;
  });
  // The merge: a min-heap of the loaded chunks by (their next message's time, file position);
  // within a chunk, messages are in (time, file) order.
  std::vector<LoadedChunk*> heap;
  std::vector<std::unique_ptr<LoadedChunk>> held;
  auto later = [](const LoadedChunk* a, const LoadedChunk* b) {
    const int64_t ta = a->entries[a->next].time_ns, tb = b->entries[b->next].time_ns;
    return ta != tb ? ta > tb : a->chunk->pos > b->chunk->pos;
  };
  auto release = [&](LoadedChunk* lc) {
    for (auto& h : held) {
      if (h.get() == lc) {
        pool_.push_back(std::move(h));
        h = std::move(held.back());
        held.pop_back();
        break;
      }
    }
  };
  ReadSummary summary;
  RawMessage msg;
  size_t next = 0;
  while (true) {
    while (next < order.size() &&
           (heap.empty() || order[next]->start_ns <= heap.front()->entries[heap.front()->next]
                                                         .time_ns)) {
      const Chunk& c = *order[next++];
      std::unique_ptr<LoadedChunk> lc;
      if (!pool_.empty()) {
        lc = std::move(pool_.back());
        pool_.pop_back();
      } else {
        lc = std::make_unique<LoadedChunk>();
      }
      HEED_RETURN_IF_ERROR(LoadChunk(c, lc.get()));
      auto& entries = lc->entries;
      HEED_RETURN_IF_ERROR(WalkChunk(
          c, lc->data,
          [&](uint32_t conn, int64_t t, uint32_t off, uint32_t len) {
            auto it = want.find(conn);
            if (it != want.end()) entries.push_back(Entry{t, off, len, it->second});
          },
          [](Connection) { return Status::Ok(); }));
      if (!std::is_sorted(entries.begin(), entries.end(),
                          [](const Entry& a, const Entry& b) { return a.time_ns < b.time_ns; })) {
        std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
          return a.time_ns < b.time_ns;
        });
      }
      if (entries.empty()) {
        pool_.push_back(std::move(lc));
        continue;
      }
      heap.push_back(lc.get());
      std::push_heap(heap.begin(), heap.end(), later);
      held.push_back(std::move(lc));
    }
    if (heap.empty()) break;
    std::pop_heap(heap.begin(), heap.end(), later);
    LoadedChunk* lc = heap.back();
    heap.pop_back();
    // Deliver from this chunk while nothing else can come first: the other loaded chunks'
    // next messages and the next chunk's start are later (ties go to the heap order).
    const int64_t limit_other = heap.empty() ? INT64_MAX : heap.front()->entries[heap.front()
                                                                                   ->next]
                                                               .time_ns;
    const int64_t limit_next = next < order.size() ? order[next]->start_ns : INT64_MAX;
    const auto& entries = lc->entries;
    const uint8_t* base = lc->data.data();
    do {
      const Entry& e = entries[lc->next++];
      msg.topic = e.topic;
      msg.log_time_ns = e.time_ns;
      msg.data = std::span<const uint8_t>(base + e.offset, e.length);
      HEED_RETURN_IF_ERROR(sink(msg));
      ++summary.messages;
    } while (lc->next < entries.size() && entries[lc->next].time_ns < limit_next &&
             (entries[lc->next].time_ns < limit_other ||
              (entries[lc->next].time_ns == limit_other &&
               lc->chunk->pos < heap.front()->chunk->pos)));
    if (lc->next < entries.size()) {
      heap.push_back(lc);
      std::push_heap(heap.begin(), heap.end(), later);
    } else {
      release(lc);
    }
  }
  return summary;
}

}  // namespace

std::string BagReaderOptions::Validate() const {
  if (max_record_bytes < 4096) return "max_record_bytes must be at least 4096";
  return {};
}

Result<std::unique_ptr<Recording>> OpenRosBag(const std::string& path,
                                              const BagReaderOptions& options) {
  const std::string bad = options.Validate();
  if (!bad.empty()) return InvalidInput(path + ": " + bad);
  auto bag = std::make_unique<BagRecording>(path, options);
  HEED_RETURN_IF_ERROR(bag->Open());
  return std::unique_ptr<Recording>(std::move(bag));
}

}  // namespace heed::recording
