// ChunkStream (mcap_chunk_stream.h): one block's records through a bounded window.
#include "src/recording/mcap_chunk_stream.h"

#include <lz4frame.h>
#include <unistd.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_estimateDStreamSize_fromFrame (exported by libzstd)
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>

#include <fmt/format.h>

#include "src/recording/mcap_format.h"

namespace heed::recording::mcap_stream {

namespace mf = mcap_format;

namespace {

std::atomic<uint64_t> g_held{0};

constexpr uint64_t kMinWindowBytes = 64u << 10;  // window mode, when the budget is tight
constexpr uint64_t kHeadBytes = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 64 + 8;  // compression ≤ 64 B

std::string Hex32(uint32_t v) { return fmt::format("0x{:08x}", v); }

}  // namespace

bool Held::Set(uint64_t n, uint64_t budget) {
  if (n <= bytes_) {
    g_held.fetch_sub(bytes_ - n, std::memory_order_relaxed);
    bytes_ = n;
    return true;
  }
  const uint64_t add = n - bytes_;
  const uint64_t after = g_held.fetch_add(add, std::memory_order_relaxed) + add;
  if (after > budget) {
    g_held.fetch_sub(add, std::memory_order_relaxed);
    return false;
  }
  bytes_ = n;
  return true;
}

uint64_t Held::Total() { return g_held.load(std::memory_order_relaxed); }

struct ChunkStream::Codec {
  ZSTD_DCtx* zstd = nullptr;
  LZ4F_dctx* lz4 = nullptr;
  bool finished = false;  // the frame(s) ended with the input
  bool sized = false;     // the decompressor's memory was estimated from the frame header
  ~Codec() {
    if (zstd) ZSTD_freeDCtx(zstd);
    if (lz4) LZ4F_freeDecompressionContext(lz4);
  }
};

void ChunkStream::Free::operator()(uint8_t* p) const { std::free(p); }

ChunkStream::ChunkStream() : codec_(std::make_unique<Codec>()) {}
ChunkStream::~ChunkStream() = default;

std::string ChunkStream::Where() const {
  return src_.chunk ? fmt::format("chunk at byte {}", src_.offset) : "";
}

Status ChunkStream::Err(const std::string& what, uint64_t pos) const {
  if (src_.chunk) {
    return InvalidInput(fmt::format("{}: byte {}: chunk at byte {}: {}", *src_.path, src_.offset,
                                    src_.offset, what));
  }
  return InvalidInput(fmt::format("{}: byte {}: {}", *src_.path, src_.offset + pos, what));
}

Status ChunkStream::BudgetError(const std::string& what, uint64_t bytes) const {
  over_budget_ = true;
  const uint64_t others = Held::Total() - held_.bytes();
  return Err(fmt::format("{} needs {} bytes held at once, which would pass max_held_chunk_bytes "
                         "{} with the {} bytes held for other chunks (raise it with "
                         "--max-chunk-mib)",
                         what, bytes, opt_.budget, others));
}

Status ChunkStream::ReadFile(uint64_t offset, uint64_t n, uint8_t* dst) const {
  if (offset > src_.file_size || n > src_.file_size - offset) {
    return InvalidInput(fmt::format("{}: byte {}: {} bytes needed, the file ends at byte {}",
                                    *src_.path, offset, n, src_.file_size));
  }
  uint64_t done = 0;
  while (done < n) {
    const ssize_t r =
        ::pread(src_.fd, dst + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0) {
      if (errno == EINTR) continue;
      return IoError(fmt::format("{}: byte {}: read failed: {}", *src_.path, offset + done,
                                 std::strerror(errno)));
    }
    if (r == 0) {
      return InvalidInput(fmt::format("{}: byte {}: unexpected end of file (file changed while "
                                      "read?)", *src_.path, offset + done));
    }
    done += static_cast<uint64_t>(r);
  }
  return Status::Ok();
}

Status ChunkStream::Open(const Source& s, const StreamOptions& o, bool keep, uint32_t* raw_crc) {
  src_ = s;
  opt_ = o;
  keep_ = keep;
  raw_crc_ = raw_crc;
  begin_ = end_ = base_ = produced_ = read_ = 0;
  in_pos_ = in_len_ = 0;
  crc_ = 0;
  want_crc_ = 0;
  ended_ = done_ = over_budget_ = false;
  codec_->finished = codec_->sized = false;
  start_ns_ = end_ns_ = 0;
  if (!s.chunk) {
    compression_.clear();
    declared_ = records_len_ = s.length;
    records_at_ = s.offset;
    return Status::Ok();
  }
  if (s.length > opt_.max_record_bytes + mf::kRecordHeaderBytes) {
    return Err(fmt::format("chunk of {} bytes exceeds max_record_bytes {}", s.length,
                           opt_.max_record_bytes));
  }
  uint8_t head[kHeadBytes];
  const uint64_t n = std::min<uint64_t>(s.length, kHeadBytes);
  if (n < mf::kRecordHeaderBytes) return Err("Chunk record shorter than its header");
  HEED_RETURN_IF_ERROR(ReadFile(s.offset, n, head));
  if (head[0] != mf::kChunk || mf::LoadU64(head + 1) != s.length - mf::kRecordHeaderBytes) {
    return Err(fmt::format("the chunk index points at a {} record of {} bytes, not a Chunk of {} "
                           "bytes (corrupt file)",
                           mf::OpName(head[0]), mf::LoadU64(head + 1),
                           s.length - mf::kRecordHeaderBytes));
  }
  const uint8_t* c = head + mf::kRecordHeaderBytes;
  const uint64_t content = s.length - mf::kRecordHeaderBytes;
  const uint64_t fixed = 8 + 8 + 8 + 4 + 4;
  if (n - mf::kRecordHeaderBytes < fixed) return Err("Chunk record shorter than its fields");
  start_ns_ = static_cast<int64_t>(mf::LoadU64(c));
  end_ns_ = static_cast<int64_t>(mf::LoadU64(c + 8));
  declared_ = mf::LoadU64(c + 16);
  want_crc_ = mf::LoadU32(c + 24);
  const uint32_t name_len = mf::LoadU32(c + 28);
  if (name_len > 64 || fixed + name_len + 8 > n - mf::kRecordHeaderBytes) {
    if (fixed + uint64_t{name_len} + 8 > content) {
      return Err(fmt::format("Chunk record: compression name of {} bytes exceeds the record",
                             name_len));
    }
    return Err(fmt::format("chunk compressed with unknown compression (a name of {} bytes; MCAP "
                           "readers know '', lz4, zstd)", name_len));
  }
  compression_.assign(reinterpret_cast<const char*>(c + fixed), name_len);
  records_len_ = mf::LoadU64(c + fixed + name_len);
  const uint64_t header = fixed + name_len + 8;
  if (records_len_ > content - header) {
    return Err(fmt::format("Chunk record: records length {} exceeds the record", records_len_));
  }
  records_at_ = s.offset + mf::kRecordHeaderBytes + header;
  if (compression_ != "" && compression_ != "lz4" && compression_ != "zstd") {
    return Err(fmt::format("chunk compressed with unknown compression '{}' (MCAP readers know "
                           "'', lz4, zstd)", compression_));
  }
  if (declared_ > opt_.max_record_bytes) {
    return Err(fmt::format("chunk's uncompressed size {} exceeds max_record_bytes {}", declared_,
                           opt_.max_record_bytes));
  }
  if (compression_.empty() && declared_ != records_len_) {
    return Err(fmt::format("uncompressed chunk of {} bytes says its size is {}", records_len_,
                           declared_));
  }
  if (raw_crc_) *raw_crc_ = mf::Crc32(*raw_crc_, head, mf::kRecordHeaderBytes + header);
  if (compression_ == "zstd") {
    if (codec_->zstd == nullptr) codec_->zstd = ZSTD_createDCtx();
    if (codec_->zstd == nullptr) return Err("zstd: cannot create a decompression context");
    ZSTD_DCtx_reset(codec_->zstd, ZSTD_reset_session_only);
  } else if (compression_ == "lz4") {
    if (codec_->lz4 == nullptr &&
        LZ4F_isError(LZ4F_createDecompressionContext(&codec_->lz4, LZ4F_VERSION))) {
      codec_->lz4 = nullptr;
      return Err("lz4: cannot create a decompression context");
    }
    LZ4F_resetDecompressionContext(codec_->lz4);
  }
  return Status::Ok();
}

Status ChunkStream::Charge() {
  const uint64_t n = cap_ + in_.capacity() + codec_bytes_;
  if (!held_.Set(n, opt_.budget)) return BudgetError("reading it", n);
  return Status::Ok();
}

Status ChunkStream::Grow(uint64_t need, uint64_t want) {
  want = std::max(want, need);
  uint64_t to = want;
  const uint64_t rest = cap_ + in_.capacity() + codec_bytes_;
  if (!held_.Set(rest - cap_ + to, opt_.budget)) {
    to = need;
    if (!held_.Set(rest - cap_ + to, opt_.budget)) {
      return BudgetError(keep_ ? "holding the chunk whole (its messages are out of log-time order)"
                               : "its window",
                         rest - cap_ + to);
    }
  }
  void* p = std::realloc(buf_.get(), to);
  if (p == nullptr) {
    held_.Set(rest, opt_.budget);
    throw std::bad_alloc();
  }
  (void)buf_.release();
  buf_.reset(static_cast<uint8_t*>(p));
  cap_ = to;
  return Status::Ok();
}

uint64_t ChunkStream::Share() const {
  const uint64_t others = Held::Total() - held_.bytes();
  const uint64_t left = others < opt_.budget ? opt_.budget - others : 0;
  return std::max(kMinWindowBytes, left / 8);
}

Status ChunkStream::RefillInput() {
  const uint64_t left = records_len_ - read_;
  const uint64_t piece =
      std::min(left, std::max<uint64_t>(in_.capacity(), std::min(kInputBytes, Share())));
  if (in_.capacity() < piece) {
    if (!held_.Set(cap_ + piece + codec_bytes_, opt_.budget)) {
      return BudgetError("its compressed input", cap_ + piece + codec_bytes_);
    }
    in_.reserve(piece);
    HEED_RETURN_IF_ERROR(Charge());  // what reserve took
  }
  in_.resize(piece);  // within capacity: no reallocation
  HEED_RETURN_IF_ERROR(ReadFile(records_at_ + read_, piece, in_.data()));
  if (raw_crc_) *raw_crc_ = mf::Crc32(*raw_crc_, in_.data(), piece);
  read_ += piece;
  in_pos_ = 0;
  in_len_ = piece;
  if (!codec_->sized) {
    // The decompressor's buffers, from the frame header, before it allocates them.
    codec_->sized = true;
    uint64_t need = 0;
    if (compression_ == "zstd") {
      const size_t est = ZSTD_estimateDStreamSize_fromFrame(in_.data(), in_len_);
      need = ZSTD_isError(est) ? 0 : est;
      need = std::max<uint64_t>(need, ZSTD_sizeof_DStream(codec_->zstd));
    } else if (in_len_ >= 6 && mf::LoadU32(in_.data()) == 0x184D2204u) {
      const unsigned id = (in_[5] >> 4) & 7;  // block maximum size: 4 64 KiB .. 7 4 MiB
      const uint64_t block = id >= 4 ? uint64_t{1} << (8 + 2 * id) : (4u << 20);
      need = 2 * block + (128u << 10);
    }
    if (need > codec_bytes_) {
      codec_bytes_ = need;
      const uint64_t n = cap_ + in_.capacity() + codec_bytes_;
      if (!held_.Set(n, opt_.budget)) {
        return BudgetError(fmt::format("its {} frame ({} bytes to decompress)", compression_, need),
                           n);
      }
    }
  }
  return Status::Ok();
}

Status ChunkStream::ProduceZstd(uint8_t* dst, uint64_t room, uint64_t* made) {
  *made = 0;
  while (true) {
    if (in_pos_ == in_len_ && read_ < records_len_) HEED_RETURN_IF_ERROR(RefillInput());
    ZSTD_inBuffer in{in_.data(), in_len_, in_pos_};
    ZSTD_outBuffer out{dst, room, 0};
    const size_t r = ZSTD_decompressStream(codec_->zstd, &out, &in);
    if (ZSTD_isError(r)) return Err(fmt::format("zstd: {}", ZSTD_getErrorName(r)));
    const bool consumed = in.pos != in_pos_;
    in_pos_ = in.pos;
    const bool exhausted = in_pos_ == in_len_ && read_ == records_len_;
    if (out.pos > 0) {
      *made = out.pos;
      if (r == 0 && exhausted) codec_->finished = true;
      return Status::Ok();
    }
    if (r == 0 && exhausted) {
      codec_->finished = true;
      return Status::Ok();
    }
    if (!consumed && exhausted) return Err("zstd: zstd frame is truncated");
    if (!consumed && room > 0 && in_pos_ < in_len_) return Err("zstd: no progress");
  }
}

Status ChunkStream::ProduceLz4(uint8_t* dst, uint64_t room, uint64_t* made) {
  *made = 0;
  while (true) {
    if (in_pos_ == in_len_ && read_ < records_len_) HEED_RETURN_IF_ERROR(RefillInput());
    size_t dsz = room, ssz = in_len_ - in_pos_;
    const size_t r =
        LZ4F_decompress(codec_->lz4, dst, &dsz, in_.data() + in_pos_, &ssz, nullptr);
    if (LZ4F_isError(r)) return Err(fmt::format("lz4: {}", LZ4F_getErrorName(r)));
    in_pos_ += ssz;
    if (r == 0) codec_->finished = true;  // the frame's end (what follows is not read)
    const bool exhausted = in_pos_ == in_len_ && read_ == records_len_;
    if (dsz > 0 || codec_->finished) {
      *made = dsz;
      return Status::Ok();
    }
    if (ssz == 0 && exhausted) return Err("lz4: lz4 frame is truncated");
    if (ssz == 0 && in_pos_ < in_len_) return Err("lz4: no progress");
  }
}

Status ChunkStream::Produce() {
  const uint64_t room = std::min(cap_ - end_, declared_ - produced_);
  if (room == 0 || (compression_.empty() ? read_ == records_len_ : codec_->finished)) {
    ended_ = true;
    return Status::Ok();
  }
  uint8_t* dst = buf_.get() + end_;
  uint64_t made = 0;
  if (compression_.empty()) {
    made = room;
    HEED_RETURN_IF_ERROR(ReadFile(records_at_ + read_, made, dst));
    if (raw_crc_) *raw_crc_ = mf::Crc32(*raw_crc_, dst, made);
    read_ += made;
  } else if (compression_ == "zstd") {
    HEED_RETURN_IF_ERROR(ProduceZstd(dst, room, &made));
  } else {
    HEED_RETURN_IF_ERROR(ProduceLz4(dst, room, &made));
  }
  if (opt_.check_crc && want_crc_ != 0) crc_ = mf::Crc32(crc_, dst, made);
  end_ += made;
  produced_ += made;
  if (made == 0) ended_ = true;
  return Status::Ok();
}

Status ChunkStream::Fill(uint64_t need) {
  while (end_ - begin_ < need && !ended_) {
    if (produced_ == declared_) {
      ended_ = true;
      break;
    }
    if (end_ == cap_) {
      if (!keep_ && begin_ > 0) {  // the window slides: what was returned is dropped
        std::memmove(buf_.get(), buf_.get() + begin_, end_ - begin_);
        base_ += begin_;
        end_ -= begin_;
        begin_ = 0;
      }
      if (end_ == cap_) {
        // Full of data: the buffer grows (doubling: only once the data has filled it).
        const uint64_t most = declared_ - base_;  // the rest of the records from buf_[0]
        if (keep_) {
          const uint64_t to = std::min(most, std::max(2 * cap_, std::min(most, kWindowBytes)));
          HEED_RETURN_IF_ERROR(Grow(to, to));
        } else {
          const uint64_t least = std::min(most, cap_ == 0 ? std::max(need, kMinWindowBytes)
                                                          : std::min(2 * cap_, begin_ + need));
          // Ahead of the reader: up to kWindowBytes, and an eighth of the budget left, so
          // that other chunks read at the same time find room.
          const uint64_t want = std::min(most, std::max(least, std::min(kWindowBytes, Share())));
          HEED_RETURN_IF_ERROR(Grow(least, cap_ == 0 ? want : least));
        }
      }
    }
    HEED_RETURN_IF_ERROR(Produce());
  }
  return Status::Ok();
}

Status ChunkStream::Finish() {
  if (produced_ < declared_) {
    return Err(fmt::format("{}: decompressed to {} bytes, the chunk says {}",
                           compression_.empty() ? "records" : compression_, produced_,
                           declared_));
  }
  if (!compression_.empty() && !codec_->finished) {
    // All the declared bytes are out: the frame must end here.
    uint8_t scratch[64];
    uint64_t more = 0;
    HEED_RETURN_IF_ERROR(compression_ == "zstd" ? ProduceZstd(scratch, sizeof(scratch), &more)
                                                : ProduceLz4(scratch, sizeof(scratch), &more));
    if (more > 0) {
      return Err(fmt::format("{}: decompresses to more than the {} bytes the chunk says",
                             compression_, declared_));
    }
    if (!codec_->finished) return Err(fmt::format("{}: {} frame is truncated", compression_,
                                                  compression_));
  }
  if (opt_.check_crc && want_crc_ != 0 && crc_ != want_crc_) {
    return Err(fmt::format("CRC {} of its {} bytes does not match the recorded {} (corrupt "
                           "chunk)", Hex32(crc_), declared_, Hex32(want_crc_)));
  }
  if (raw_crc_ && src_.chunk) {
    // The bytes of the record not read yet (after an lz4 frame's end, after the records).
    uint64_t at = records_at_ + read_;
    const uint64_t end = src_.offset + src_.length;
    uint8_t tmp[4096];
    while (at < end) {
      const uint64_t n = std::min<uint64_t>(end - at, sizeof(tmp));
      HEED_RETURN_IF_ERROR(ReadFile(at, n, tmp));
      *raw_crc_ = mf::Crc32(*raw_crc_, tmp, n);
      at += n;
    }
  }
  done_ = true;
  return Status::Ok();
}

Status ChunkStream::Next(Record* r, bool* done) {
  *done = false;
  if (done_) {
    *done = true;
    return Status::Ok();
  }
  HEED_RETURN_IF_ERROR(Fill(mf::kRecordHeaderBytes));
  const uint64_t avail = end_ - begin_;
  if (avail == 0 && ended_) {
    HEED_RETURN_IF_ERROR(Finish());
    *done = true;
    return Status::Ok();
  }
  const uint64_t pos = base_ + begin_;
  if (avail < mf::kRecordHeaderBytes) {
    if (produced_ < declared_) return Finish();  // the size error
    return Err(src_.chunk ? "ends inside a record header" : "the data read ends inside a record "
                                                            "header", pos);
  }
  const uint8_t* p = buf_.get() + begin_;
  const uint8_t op = p[0];
  const uint64_t len = mf::LoadU64(p + 1);
  if (len > declared_ - pos - mf::kRecordHeaderBytes) {
    return Err(fmt::format("{} record of {} bytes runs past {}", mf::OpName(op), len,
                           src_.chunk ? "its chunk" : "the data read"),
               pos);
  }
  const uint64_t total = mf::kRecordHeaderBytes + len;
  if (!keep_ && total > cap_) {
    // A record larger than the window: refused now if it cannot be held (before the data).
    const uint64_t others = Held::Total() - held_.bytes();
    const uint64_t n = total + in_.capacity() + codec_bytes_;
    if (others > opt_.budget || n > opt_.budget - others) {
      return BudgetError(fmt::format("its {} record of {} bytes", mf::OpName(op), len), n);
    }
  }
  HEED_RETURN_IF_ERROR(Fill(total));
  if (end_ - begin_ < total) {
    if (produced_ < declared_) return Finish();
    return Err(fmt::format("{} record of {} bytes runs past {}", mf::OpName(op), len,
                           src_.chunk ? "its chunk" : "the data read"),
               pos);
  }
  p = buf_.get() + begin_;
  r->op = op;
  r->content = p + mf::kRecordHeaderBytes;
  r->length = len;
  r->pos = base_ + begin_;
  begin_ += total;
  return Status::Ok();
}

void ChunkStream::Shrink(uint64_t keep_bytes) {
  if (cap_ > keep_bytes) {
    buf_.reset();
    cap_ = begin_ = end_ = 0;
  }
  if (in_.capacity() > keep_bytes) std::vector<uint8_t>().swap(in_);
  if (codec_bytes_ > keep_bytes) {
    codec_ = std::make_unique<Codec>();
    codec_bytes_ = 0;
  }
  held_.Set(cap_ + in_.capacity() + codec_bytes_, UINT64_MAX);
}

}  // namespace heed::recording::mcap_stream
