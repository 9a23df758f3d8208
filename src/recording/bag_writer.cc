#include "heed/recording/bag_writer.h"

#include <lz4frame.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string_view>

namespace heed::recording {
namespace {

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
constexpr size_t kBagHeaderBytes = 4096;  // header + padding, as rosbag writes it

void PutU32(std::string* s, uint32_t v) { s->append(reinterpret_cast<const char*>(&v), 4); }
void PutU64(std::string* s, uint64_t v) { s->append(reinterpret_cast<const char*>(&v), 8); }
std::string U8(uint8_t v) { return std::string(1, static_cast<char>(v)); }
std::string U32(uint32_t v) {
  std::string s;
  PutU32(&s, v);
  return s;
}
std::string U64(uint64_t v) {
  std::string s;
  PutU64(&s, v);
  return s;
}
std::string Time(int64_t ns) {
  std::string s;
  PutU32(&s, static_cast<uint32_t>(ns / 1000000000));
  PutU32(&s, static_cast<uint32_t>(ns % 1000000000));
  return s;
}

// Header fields "name=value", each prefixed by its length.
std::string Fields(std::initializer_list<std::pair<std::string_view, std::string_view>> fields) {
  std::string s;
  for (const auto& [name, value] : fields) {
    PutU32(&s, static_cast<uint32_t>(name.size() + 1 + value.size()));
    s.append(name);
    s.push_back('=');
    s.append(value);
  }
  return s;
}

// A record: header length, header, data length (the data follows).
void AppendRecord(std::string* out, const std::string& header, std::string_view data) {
  PutU32(out, static_cast<uint32_t>(header.size()));
  out->append(header);
  PutU32(out, static_cast<uint32_t>(data.size()));
  out->append(data);
}

std::string BagHeader(uint64_t index_pos, uint32_t conns, uint32_t chunks) {
  const std::string h = Fields({{"op", U8(0x03)},
                                {"index_pos", U64(index_pos)},
                                {"conn_count", U32(conns)},
                                {"chunk_count", U32(chunks)}});
  std::string out;
  AppendRecord(&out, h, std::string(kBagHeaderBytes - h.size(), ' '));
  return out;
}

std::string ConnectionRecord(uint32_t id, const BagConnection& c) {
  std::string data = c.callerid.empty()
                         ? Fields({{"topic", c.topic},
                                   {"type", c.type},
                                   {"md5sum", c.md5sum},
                                   {"message_definition", c.message_definition}})
                         : Fields({{"topic", c.topic},
                                   {"type", c.type},
                                   {"md5sum", c.md5sum},
                                   {"message_definition", c.message_definition},
                                   {"callerid", c.callerid}});
  if (c.latching) data += Fields({{"latching", "1"}});
  std::string out;
  AppendRecord(&out, Fields({{"op", U8(0x07)}, {"conn", U32(id)}, {"topic", c.topic}}), data);
  return out;
}

}  // namespace

std::string BagWriterOptions::Validate() const {
  if (compression != "none" && compression != "lz4") {
    return "compression must be none or lz4, not '" + compression + "'";
  }
  if (chunk_bytes < 1024 || chunk_bytes > (1u << 30)) {
    return "chunk_bytes must be within [1024, 2^30]";
  }
  return {};
}

BagWriter::BagWriter(std::string path, std::string tmp_path, std::FILE* f,
                     BagWriterOptions options)
    : path_(std::move(path)), tmp_path_(std::move(tmp_path)), f_(f), options_(options) {}

BagWriter::~BagWriter() {
  if (f_ != nullptr) std::fclose(f_);
  if (!closed_) std::remove(tmp_path_.c_str());
}

Result<std::unique_ptr<BagWriter>> BagWriter::Create(const std::string& path,
                                                     const BagWriterOptions& options) {
  const std::string bad = options.Validate();
  if (!bad.empty()) return InvalidInput(path + ": " + bad);
  const std::filesystem::path p(path);
  const std::string tmp = (p.parent_path() / ("." + p.filename().string() + ".partial")).string();
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return IoError(path + ": cannot write: " + std::strerror(errno));
  std::unique_ptr<BagWriter> w(new BagWriter(path, tmp, f, options));
  std::setvbuf(f, nullptr, _IOFBF, 1 << 20);
  HEED_RETURN_IF_ERROR(w->Put(std::string(kMagic) + BagHeader(0, 0, 0)));
  return w;
}

Status BagWriter::Put(const std::string& bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), f_) != bytes.size()) {
    return IoError(path_ + ": write failed: " + std::strerror(errno));
  }
  pos_ += bytes.size();
  return Status::Ok();
}

Result<uint32_t> BagWriter::AddConnection(const BagConnection& c) {
  if (closed_) return InvalidInput(path_ + ": AddConnection after Close");
  if (c.topic.empty() || c.type.empty()) {
    return InvalidInput(path_ + ": a connection needs a topic and a type");
  }
  connections_.push_back(c);
  if (connections_.back().md5sum.empty()) connections_.back().md5sum = "*";
  written_.push_back(false);
  return static_cast<uint32_t>(connections_.size() - 1);
}

Status BagWriter::Write(uint32_t conn, int64_t log_time_ns, std::span<const uint8_t> data) {
  if (closed_) return InvalidInput(path_ + ": Write after Close");
  if (conn >= connections_.size()) {
    return InvalidInput(path_ + ": unknown connection " + std::to_string(conn));
  }
  if (log_time_ns < 0 || log_time_ns / 1000000000 > 0xffffffffLL) {
    return InvalidInput(path_ + ": message time " + std::to_string(log_time_ns) +
                        " ns is outside the ROS 1 time range");
  }
  if (data.size() > (1u << 30)) return InvalidInput(path_ + ": message over 1 GiB");
  if (!written_[conn]) {
    chunk_ += ConnectionRecord(conn, connections_[conn]);
    written_[conn] = true;
  }
  if (current_.counts.empty()) {
    current_.start_ns = current_.end_ns = log_time_ns;
  } else {
    current_.start_ns = std::min(current_.start_ns, log_time_ns);
    current_.end_ns = std::max(current_.end_ns, log_time_ns);
  }
  ++current_.counts[conn];
  chunk_index_[conn].emplace_back(log_time_ns, static_cast<uint32_t>(chunk_.size()));
  AppendRecord(&chunk_, Fields({{"op", U8(0x02)}, {"conn", U32(conn)}, {"time", Time(log_time_ns)}}),
               std::string_view(reinterpret_cast<const char*>(data.data()), data.size()));
  ++messages_;
  if (chunk_.size() >= options_.chunk_bytes) return FlushChunk();
  return Status::Ok();
}

Status BagWriter::FlushChunk() {
  if (current_.counts.empty()) return Status::Ok();
  current_.pos = pos_;
  std::string packed;
  if (options_.compression == "lz4") {
    // The settings of ROS's roslz4 stream (a standard LZ4 frame).
    LZ4F_preferences_t prefs;
    std::memset(&prefs, 0, sizeof(prefs));
    prefs.frameInfo.blockSizeID = LZ4F_max1MB;
    prefs.frameInfo.blockMode = LZ4F_blockIndependent;
    prefs.frameInfo.contentChecksumFlag = LZ4F_contentChecksumEnabled;
    packed.resize(LZ4F_compressFrameBound(chunk_.size(), &prefs));
    const size_t n =
        LZ4F_compressFrame(packed.data(), packed.size(), chunk_.data(), chunk_.size(), &prefs);
    if (LZ4F_isError(n)) {
      return InvalidInput(path_ + ": lz4 compression failed: " + LZ4F_getErrorName(n));
    }
    packed.resize(n);
  }
  const std::string_view data = options_.compression == "lz4" ? std::string_view(packed)
                                                               : std::string_view(chunk_);
  std::string out;
  AppendRecord(&out,
               Fields({{"op", U8(0x05)},
                       {"compression", options_.compression},
                       {"size", U32(static_cast<uint32_t>(chunk_.size()))}}),
               data);
  for (const auto& [conn, entries] : chunk_index_) {
    std::string idx;
    for (const auto& [t, off] : entries) {
      idx += Time(t);
      PutU32(&idx, off);
    }
    AppendRecord(&out,
                 Fields({{"op", U8(0x04)},
                         {"ver", U32(1)},
                         {"conn", U32(conn)},
                         {"count", U32(static_cast<uint32_t>(entries.size()))}}),
                 idx);
  }
  HEED_RETURN_IF_ERROR(Put(out));
  chunks_.push_back(std::move(current_));
  current_ = ChunkInfo{};
  chunk_.clear();
  chunk_index_.clear();
  return Status::Ok();
}

Result<BagWriteSummary> BagWriter::Close() {
  if (closed_) return InvalidInput(path_ + ": closed twice");
  HEED_RETURN_IF_ERROR(FlushChunk());
  const uint64_t index_pos = pos_;
  std::string out;
  for (size_t i = 0; i < connections_.size(); ++i) {
    out += ConnectionRecord(static_cast<uint32_t>(i), connections_[i]);
  }
  for (const ChunkInfo& c : chunks_) {
    std::string data;
    for (const auto& [conn, n] : c.counts) {
      PutU32(&data, conn);
      PutU32(&data, n);
    }
    AppendRecord(&out,
                 Fields({{"op", U8(0x06)},
                         {"ver", U32(1)},
                         {"chunk_pos", U64(c.pos)},
                         {"start_time", Time(c.start_ns)},
                         {"end_time", Time(c.end_ns)},
                         {"count", U32(static_cast<uint32_t>(c.counts.size()))}}),
                 data);
  }
  HEED_RETURN_IF_ERROR(Put(out));
  const std::string header = BagHeader(index_pos, static_cast<uint32_t>(connections_.size()),
                                       static_cast<uint32_t>(chunks_.size()));
  if (std::fseek(f_, static_cast<long>(kMagic.size()), SEEK_SET) != 0 ||
      std::fwrite(header.data(), 1, header.size(), f_) != header.size()) {
    return IoError(path_ + ": write failed: " + std::strerror(errno));
  }
  const int rc = std::fclose(f_);
  f_ = nullptr;
  if (rc != 0) return IoError(path_ + ": write failed: " + std::strerror(errno));
  std::error_code ec;
  std::filesystem::rename(tmp_path_, path_, ec);
  if (ec) return IoError(path_ + ": cannot rename the written bag into place: " + ec.message());
  closed_ = true;
  BagWriteSummary s;
  s.messages = messages_;
  s.connections = static_cast<uint32_t>(connections_.size());
  s.chunks = static_cast<uint32_t>(chunks_.size());
  s.bytes = pos_;
  return s;
}

}  // namespace heed::recording
