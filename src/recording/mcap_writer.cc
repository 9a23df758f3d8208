#include "heed/recording/mcap_writer.h"

#include <lz4frame.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <vector>

#include <fmt/format.h>

#include "src/recording/mcap_format.h"

namespace heed::recording {

namespace mf = mcap_format;

std::string McapWriterOptions::Validate() const {
  if (compression != "" && compression != "lz4" && compression != "zstd") {
    return fmt::format("compression '{}' (one of '', lz4, zstd)", compression);
  }
  if (chunk_bytes < 64 || chunk_bytes > (1ull << 30)) {
    return "chunk_bytes must be in [64, 2^30]";
  }
  if (zstd_level < 1 || zstd_level > 19) return "zstd_level must be in [1, 19]";
  return "";
}

namespace {

void PutU8(std::string* s, uint8_t v) { s->push_back(static_cast<char>(v)); }
void PutU16(std::string* s, uint16_t v) { s->append(reinterpret_cast<const char*>(&v), 2); }
void PutU32(std::string* s, uint32_t v) { s->append(reinterpret_cast<const char*>(&v), 4); }
void PutU64(std::string* s, uint64_t v) { s->append(reinterpret_cast<const char*>(&v), 8); }
void PutStr(std::string* s, std::string_view v) {
  PutU32(s, static_cast<uint32_t>(v.size()));
  s->append(v);
}
// Appends opcode + content length + content.
void PutRecord(std::string* s, uint8_t op, const std::string& content) {
  PutU8(s, op);
  PutU64(s, content.size());
  s->append(content);
}

struct Schema {
  std::string name, definition;
};
struct Channel {
  std::string topic;
  uint16_t schema_id = 0;
};

}  // namespace

struct McapWriter::Impl {
  std::string path, tmp;
  McapWriterOptions opt;
  FILE* file = nullptr;
  bool closed = false;
  Status failed;  // sticky: the first write error
  uint64_t pos = 0;
  uint32_t data_crc = 0;
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  std::set<uint16_t> written_schemas, written_channels;
  // The open chunk.
  std::string chunk;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index;  // ch -> (t, off)
  uint64_t chunk_start_ns = 0, chunk_end_ns = 0, chunk_messages = 0;
  std::string chunk_indexes;  // ChunkIndex records for the summary
  // Statistics.
  uint64_t messages = 0, chunks = 0;
  uint64_t start_ns = 0, end_ns = 0;
  std::map<uint16_t, uint64_t> channel_counts;
  std::string compressed;

  ~Impl() {
    if (file) std::fclose(file);
    if (!closed && !tmp.empty()) std::remove(tmp.c_str());
  }

  Status Emit(const std::string& bytes, bool data_section) {
    if (!failed.ok()) return failed;
    if (std::fwrite(bytes.data(), 1, bytes.size(), file) != bytes.size()) {
      failed = IoError(fmt::format("{}: write failed: {}", path, std::strerror(errno)));
      return failed;
    }
    if (data_section) {
      data_crc = mf::Crc32(data_crc, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    }
    pos += bytes.size();
    return Status::Ok();
  }

  std::string SchemaRecord(uint16_t id) const {
    const Schema& s = schemas.at(id);
    std::string c;
    PutU16(&c, id);
    PutStr(&c, s.name);
    PutStr(&c, "ros2msg");
    PutStr(&c, s.definition);
    std::string r;
    PutRecord(&r, mf::kSchema, c);
    return r;
  }
  std::string ChannelRecord(uint16_t id) const {
    const Channel& ch = channels.at(id);
    std::string c;
    PutU16(&c, id);
    PutU16(&c, ch.schema_id);
    PutStr(&c, ch.topic);
    PutStr(&c, "cdr");
    PutU32(&c, 0);  // metadata: empty map
    std::string r;
    PutRecord(&r, mf::kChannel, c);
    return r;
  }

  Status Compress(const std::string& in, std::string* out) const {
    if (opt.compression == "zstd") {
      out->resize(ZSTD_compressBound(in.size()));
      const size_t r = ZSTD_compress(out->data(), out->size(), in.data(), in.size(), opt.zstd_level);
      if (ZSTD_isError(r)) return IoError(path + ": zstd: " + ZSTD_getErrorName(r));
      out->resize(r);
      return Status::Ok();
    }
    LZ4F_preferences_t prefs;
    std::memset(&prefs, 0, sizeof(prefs));
    prefs.frameInfo.contentSize = in.size();
    out->resize(LZ4F_compressFrameBound(in.size(), &prefs));
    const size_t r = LZ4F_compressFrame(out->data(), out->size(), in.data(), in.size(), &prefs);
    if (LZ4F_isError(r)) return IoError(path + ": lz4: " + LZ4F_getErrorName(r));
    out->resize(r);
    return Status::Ok();
  }

  Status FinishChunk() {
    if (chunk_messages == 0) return Status::Ok();
    const uint32_t crc =
        mf::Crc32(0, reinterpret_cast<const uint8_t*>(chunk.data()), chunk.size());
    const std::string* records = &chunk;
    if (!opt.compression.empty()) {
      HEED_RETURN_IF_ERROR(Compress(chunk, &compressed));
      records = &compressed;
    }
    std::string c;
    PutU64(&c, chunk_start_ns);
    PutU64(&c, chunk_end_ns);
    PutU64(&c, chunk.size());
    PutU32(&c, crc);
    PutStr(&c, opt.compression);
    PutU64(&c, records->size());
    c.append(*records);
    std::string rec;
    PutRecord(&rec, mf::kChunk, c);
    const uint64_t chunk_at = pos;
    HEED_RETURN_IF_ERROR(Emit(rec, true));
    const uint64_t chunk_length = pos - chunk_at;
    std::string indexes, offsets;
    for (auto& [ch, entries] : chunk_index) {
      std::stable_sort(entries.begin(), entries.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
      PutU16(&offsets, ch);
      PutU64(&offsets, pos + indexes.size());
      std::string m;
      PutU16(&m, ch);
      PutU32(&m, static_cast<uint32_t>(entries.size() * 16));
      for (const auto& [t, off] : entries) {
        PutU64(&m, t);
        PutU64(&m, off);
      }
      PutRecord(&indexes, mf::kMessageIndex, m);
    }
    HEED_RETURN_IF_ERROR(Emit(indexes, true));
    std::string ci;
    PutU64(&ci, chunk_start_ns);
    PutU64(&ci, chunk_end_ns);
    PutU64(&ci, chunk_at);
    PutU64(&ci, chunk_length);
    PutU32(&ci, static_cast<uint32_t>(offsets.size()));
    ci.append(offsets);
    PutU64(&ci, indexes.size());
    PutStr(&ci, opt.compression);
    PutU64(&ci, records->size());
    PutU64(&ci, chunk.size());
    PutRecord(&chunk_indexes, mf::kChunkIndex, ci);
    ++chunks;
    chunk.clear();
    chunk_index.clear();
    chunk_messages = 0;
    return Status::Ok();
  }
};

McapWriter::McapWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
McapWriter::~McapWriter() = default;

Result<std::unique_ptr<McapWriter>> McapWriter::Create(const std::string& path,
                                                       const McapWriterOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("McapWriterOptions: " + e);
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->opt = options;
  const std::filesystem::path p(path);
  impl->tmp = (p.parent_path() / ("." + p.filename().string() + ".tmp-" +
                                  std::to_string(::getpid())))
                  .string();
  impl->file = std::fopen(impl->tmp.c_str(), "wb");
  if (!impl->file) {
    impl->tmp.clear();
    return IoError(fmt::format("{}: cannot create: {}", path, std::strerror(errno)));
  }
  std::string head(reinterpret_cast<const char*>(mf::kMagic), sizeof(mf::kMagic));
  std::string c;
  PutStr(&c, options.profile);
  PutStr(&c, options.library);
  PutRecord(&head, mf::kHeader, c);
  HEED_RETURN_IF_ERROR(impl->Emit(head, true));
  return std::unique_ptr<McapWriter>(new McapWriter(std::move(impl)));
}

Result<uint16_t> McapWriter::AddSchema(const std::string& name, const std::string& definition) {
  if (impl_->schemas.size() >= 65535) return InvalidInput(impl_->path + ": too many schemas");
  const uint16_t id = static_cast<uint16_t>(impl_->schemas.size() + 1);
  impl_->schemas[id] = {name, definition};
  return id;
}

Result<uint16_t> McapWriter::AddChannel(const std::string& topic, uint16_t schema_id) {
  if (!impl_->schemas.count(schema_id)) {
    return InvalidInput(fmt::format("{}: channel {}: unknown schema id {}", impl_->path, topic,
                                    schema_id));
  }
  if (impl_->channels.size() >= 65535) return InvalidInput(impl_->path + ": too many channels");
  const uint16_t id = static_cast<uint16_t>(impl_->channels.size());
  impl_->channels[id] = {topic, schema_id};
  return id;
}

Status McapWriter::Write(uint16_t channel_id, int64_t log_time_ns, std::span<const uint8_t> data,
                         int64_t publish_time_ns) {
  Impl& w = *impl_;
  if (w.closed) return InvalidInput(w.path + ": write after Close()");
  auto ch = w.channels.find(channel_id);
  if (ch == w.channels.end()) {
    return InvalidInput(fmt::format("{}: unknown channel id {}", w.path, channel_id));
  }
  if (log_time_ns < 0) {
    return InvalidInput(fmt::format("{}: negative log time {}", w.path, log_time_ns));
  }
  const uint64_t t = static_cast<uint64_t>(log_time_ns);
  std::string pre;  // schema and channel records before their first message
  if (!w.written_channels.count(channel_id)) {
    if (!w.written_schemas.count(ch->second.schema_id)) {
      pre += w.SchemaRecord(ch->second.schema_id);
      w.written_schemas.insert(ch->second.schema_id);
    }
    pre += w.ChannelRecord(channel_id);
    w.written_channels.insert(channel_id);
  }
  std::string* out = w.opt.chunked ? &w.chunk : &pre;
  if (w.opt.chunked) w.chunk += pre;
  const uint64_t msg_at = out->size();
  PutU8(out, mf::kMessage);
  PutU64(out, mf::kMessagePrefixBytes + data.size());
  PutU16(out, channel_id);
  PutU32(out, static_cast<uint32_t>(w.channel_counts[channel_id]));  // sequence
  PutU64(out, t);
  PutU64(out, publish_time_ns < 0 ? t : static_cast<uint64_t>(publish_time_ns));
  out->append(reinterpret_cast<const char*>(data.data()), data.size());
  if (w.messages == 0 || t < w.start_ns) w.start_ns = t;
  if (w.messages == 0 || t > w.end_ns) w.end_ns = t;
  ++w.messages;
  ++w.channel_counts[channel_id];
  if (!w.opt.chunked) return w.Emit(pre, true);
  if (w.chunk_messages == 0 || t < w.chunk_start_ns) w.chunk_start_ns = t;
  if (w.chunk_messages == 0 || t > w.chunk_end_ns) w.chunk_end_ns = t;
  ++w.chunk_messages;
  w.chunk_index[channel_id].push_back({t, msg_at});
  if (w.chunk.size() >= w.opt.chunk_bytes) return w.FinishChunk();
  return Status::Ok();
}

Result<McapWriteSummary> McapWriter::Close() {
  Impl& w = *impl_;
  if (w.closed) return InvalidInput(w.path + ": closed twice");
  HEED_RETURN_IF_ERROR(w.FinishChunk());
  std::string end;
  std::string c;
  PutU32(&c, w.data_crc);
  PutRecord(&end, mf::kDataEnd, c);
  HEED_RETURN_IF_ERROR(w.Emit(end, false));
  uint64_t summary_start = 0, summary_offset_start = 0;
  std::string summary;  // from summary_start to the footer
  if (w.opt.summary) {
    summary_start = w.pos;
    std::string offsets;
    auto group = [&](uint8_t op, const std::string& records) {
      if (records.empty()) return;
      PutU8(&offsets, mf::kSummaryOffset);
      PutU64(&offsets, 1 + 8 + 8);
      PutU8(&offsets, op);
      PutU64(&offsets, summary_start + summary.size());
      PutU64(&offsets, records.size());
      summary += records;
    };
    std::string schemas, channels, stats, counts;
    for (const auto& [id, s] : w.schemas) schemas += w.SchemaRecord(id);
    for (const auto& [id, ch] : w.channels) channels += w.ChannelRecord(id);
    for (const auto& [id, n] : w.channel_counts) {
      PutU16(&counts, id);
      PutU64(&counts, n);
    }
    std::string sc;
    PutU64(&sc, w.messages);
    PutU16(&sc, static_cast<uint16_t>(w.schemas.size()));
    PutU32(&sc, static_cast<uint32_t>(w.channels.size()));
    PutU32(&sc, 0);  // attachments
    PutU32(&sc, 0);  // metadata
    PutU32(&sc, static_cast<uint32_t>(w.chunks));
    PutU64(&sc, w.start_ns);
    PutU64(&sc, w.end_ns);
    PutU32(&sc, static_cast<uint32_t>(counts.size()));
    sc += counts;
    PutRecord(&stats, mf::kStatistics, sc);
    group(mf::kSchema, schemas);
    group(mf::kChannel, channels);
    group(mf::kStatistics, stats);
    group(mf::kChunkIndex, w.chunk_indexes);
    summary_offset_start = summary_start + summary.size();
    summary += offsets;
  }
  std::string footer;
  PutU8(&footer, mf::kFooter);
  PutU64(&footer, mf::kFooterContentBytes);
  PutU64(&footer, summary_start);
  PutU64(&footer, summary_offset_start);
  uint32_t crc = 0;
  if (w.opt.summary) {
    crc = mf::Crc32(0, reinterpret_cast<const uint8_t*>(summary.data()), summary.size());
    crc = mf::Crc32(crc, reinterpret_cast<const uint8_t*>(footer.data()), footer.size());
  }
  PutU32(&footer, crc);
  footer.append(reinterpret_cast<const char*>(mf::kMagic), sizeof(mf::kMagic));
  HEED_RETURN_IF_ERROR(w.Emit(summary, false));
  HEED_RETURN_IF_ERROR(w.Emit(footer, false));
  const bool flushed = std::fflush(w.file) == 0 && ::fsync(::fileno(w.file)) == 0;
  const bool closed_ok = std::fclose(w.file) == 0;
  w.file = nullptr;
  if (!flushed || !closed_ok) {
    return IoError(fmt::format("{}: write failed: {}", w.path, std::strerror(errno)));
  }
  if (std::rename(w.tmp.c_str(), w.path.c_str()) != 0) {
    return IoError(fmt::format("{}: cannot rename into place: {}", w.path, std::strerror(errno)));
  }
  w.closed = true;
  return McapWriteSummary{w.messages, w.chunks, w.pos};
}

}  // namespace heed::recording
