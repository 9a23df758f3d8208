// MCAP files made by hand (issue #22, item 3): chunks overlapping in time, chunks out of time
// order, chunks that declare more than they hold, chunks larger than the budget on held chunk
// bytes — read in log-time order identical to the same messages written without overlap, or
// refused with one line, in bounded time and memory (a forked child under RLIMIT_CPU and,
// without sanitizers, RLIMIT_AS; its peak resident set asserted only without sanitizers).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zstd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include "heed/recording/mcap.h"
#include "src/testing/bounded.h"

namespace heed::recording {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("heed_mcap_overlap_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void WriteFile(const std::string& p, const std::string& content) {
  std::ofstream(p, std::ios::binary) << content;
}

struct Bytes {
  std::string b;
  Bytes& U8(uint8_t v) { b.push_back(static_cast<char>(v)); return *this; }
  Bytes& U16(uint16_t v) { b.append(reinterpret_cast<const char*>(&v), 2); return *this; }
  Bytes& U32(uint32_t v) { b.append(reinterpret_cast<const char*>(&v), 4); return *this; }
  Bytes& U64(uint64_t v) { b.append(reinterpret_cast<const char*>(&v), 8); return *this; }
  Bytes& Str(const std::string& s) { U32(static_cast<uint32_t>(s.size())); b += s; return *this; }
  Bytes& Raw(const std::string& s) { b += s; return *this; }
};
std::string Record(uint8_t op, const std::string& content) {
  Bytes r;
  r.U8(op).U64(content.size()).Raw(content);
  return r.b;
}
const std::string kMagic("\x89MCAP0\r\n", 8);
std::string Header() { return Record(0x01, Bytes().Str("").Str("test").b); }
std::string Channel() {
  return Record(0x04, Bytes().U16(1).U16(0).Str("/bulk").Str("bulk").U32(0).b);
}
std::string MessagePrefix(uint32_t seq, uint64_t t, uint64_t data_bytes) {
  Bytes r;
  r.U8(0x05).U64(2 + 4 + 8 + 8 + data_bytes).U16(1).U32(seq).U64(t).U64(t);
  return r.b;
}
std::string Message(uint32_t seq, uint64_t t, const std::string& data) {
  return MessagePrefix(seq, t, data.size()) + data;
}

// A chunk: its records as written (uncompressed), their compressed bytes, what it declares.
struct Chunk {
  std::string records;  // empty when built by streaming (Zstd1GiB)
  std::string compressed;
  std::string compression = "zstd";
  uint64_t declared = 0;
  uint64_t t0 = 0, t1 = 0;
  std::vector<std::pair<uint64_t, uint64_t>> index;  // (log time, offset in the records)
};

Chunk MakeChunk(const std::vector<std::tuple<uint32_t, uint64_t, std::string>>& messages,
                const std::string& compression = "zstd") {
  Chunk c;
  c.compression = compression;
  bool first = true;
  for (const auto& [seq, t, data] : messages) {
    c.index.emplace_back(t, c.records.size());
    c.records += Message(seq, t, data);
    c.t0 = first ? t : std::min(c.t0, t);
    c.t1 = first ? t : std::max(c.t1, t);
    first = false;
  }
  c.declared = c.records.size();
  if (compression == "zstd") {
    c.compressed.resize(ZSTD_compressBound(c.records.size()));
    c.compressed.resize(ZSTD_compress(c.compressed.data(), c.compressed.size(),
                                      c.records.data(), c.records.size(), 1));
  } else {
    c.compressed = c.records;
  }
  return c;
}

// A zstd chunk holding (and declaring) exactly 1 GiB, compressed as it is made (the records
// are never in memory): `messages` messages of equal size, at times t0 + 3 i (+ k), all zeros.
Chunk Zstd1GiB(uint64_t messages, uint64_t t0, uint64_t k) {
  Chunk c;
  c.declared = uint64_t{1} << 30;
  const uint64_t record = c.declared / messages;
  const uint64_t data = record - 9 - 22;
  ZSTD_CCtx* z = ZSTD_createCCtx();
  ZSTD_CCtx_setParameter(z, ZSTD_c_compressionLevel, 1);
  ZSTD_CCtx_setPledgedSrcSize(z, c.declared);
  std::string zeros(std::min<uint64_t>(data, 1u << 20), '\0');
  std::vector<char> out(ZSTD_CStreamOutSize());
  auto feed = [&](const char* p, size_t n, ZSTD_EndDirective end) {
    ZSTD_inBuffer in{p, n, 0};
    while (true) {
      ZSTD_outBuffer o{out.data(), out.size(), 0};
      const size_t left = ZSTD_compressStream2(z, &o, &in, end);
      c.compressed.append(out.data(), o.pos);
      if (end == ZSTD_e_end ? left == 0 : in.pos == in.size) break;
    }
  };
  for (uint64_t i = 0; i < messages; ++i) {
    const uint64_t t = t0 + 3 * i + k;
    c.index.emplace_back(t, i * record);
    const std::string prefix = MessagePrefix(static_cast<uint32_t>(i), t, data);
    feed(prefix.data(), prefix.size(), ZSTD_e_continue);
    for (uint64_t done = 0; done < data; done += zeros.size()) {
      feed(zeros.data(), std::min<uint64_t>(zeros.size(), data - done), ZSTD_e_continue);
    }
  }
  feed(nullptr, 0, ZSTD_e_end);
  ZSTD_freeCCtx(z);
  c.t0 = t0 + k;
  c.t1 = t0 + 3 * (messages - 1) + k;
  return c;
}

std::string ChunkRecord(const Chunk& c, uint64_t declared) {
  return Record(0x06, Bytes()
                          .U64(c.t0)
                          .U64(c.t1)
                          .U64(declared)
                          .U32(0)
                          .Str(c.compression)
                          .U64(c.compressed.size())
                          .Raw(c.compressed)
                          .b);
}

// Magic, header, channel, the chunks and DataEnd; then, `summary`, a message index after each
// chunk and a summary (channel, chunk indexes) readers use instead of a scan; else a footer
// without a summary (readers scan). `declared` overrides the chunks' uncompressed sizes.
std::string File(const std::vector<Chunk>& chunks, bool summary = false,
                 const std::vector<uint64_t>& declared = {}) {
  std::string f = kMagic + Header() + Channel();
  std::string indexes;
  for (size_t i = 0; i < chunks.size(); ++i) {
    const Chunk& c = chunks[i];
    const uint64_t size = i < declared.size() ? declared[i] : c.declared;
    const uint64_t at = f.size();
    f += ChunkRecord(c, size);
    const uint64_t length = f.size() - at;
    const uint64_t index_at = f.size();
    if (summary) {
      Bytes entries;
      for (const auto& [t, off] : c.index) entries.U64(t).U64(off);
      f += Record(0x07, Bytes().U16(1).U32(static_cast<uint32_t>(entries.b.size()))
                            .Raw(entries.b).b);
    }
    Bytes offsets;
    if (summary) offsets.U16(1).U64(index_at);
    indexes += Record(0x08, Bytes()
                                .U64(c.t0)
                                .U64(c.t1)
                                .U64(at)
                                .U64(length)
                                .U32(static_cast<uint32_t>(offsets.b.size()))
                                .Raw(offsets.b)
                                .U64(f.size() - index_at)
                                .Str(c.compression)
                                .U64(c.compressed.size())
                                .U64(size)
                                .b);
  }
  f += Record(0x0F, Bytes().U32(0).b);
  uint64_t summary_start = 0;
  if (summary) {
    summary_start = f.size();
    f += Channel() + indexes;
  }
  f += Record(0x02, Bytes().U64(summary_start).U64(0).U32(0).b);
  return f + kMagic;
}

// Peak memory is asserted only without sanitizers (ASan's quarantine keeps freed blocks
// resident; a forked child starts with its parent's pages).
constexpr bool kBoundPeak = heed::testing::kCapAddressSpace;

struct ChildResult {
  int code = -1;  // -1: killed (over the CPU cap, say)
  long peak_mib = 0;  // the child's peak resident set above the parent's at the fork
  double seconds = 0;
};

long ResidentMib() {
  long pages = 0, resident = 0;
  std::ifstream("/proc/self/statm") >> pages >> resident;
  return resident * sysconf(_SC_PAGESIZE) / (1 << 20);
}

// `body` in a child process with `cpu_seconds` of CPU and, without sanitizers, `as_bytes` of
// address space; its exit code, peak resident set (above the parent's, which a forked child
// starts with) and wall time.
ChildResult InChild(const std::function<int()>& body, int cpu_seconds = 30,
                    uint64_t as_bytes = uint64_t{3} << 30) {
  std::fflush(nullptr);
  const long parent_mib = ResidentMib();
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    if (heed::testing::kCapAddressSpace) {
      rlimit as{as_bytes, as_bytes};
      setrlimit(RLIMIT_AS, &as);
    }
    rlimit cpu{static_cast<rlim_t>(cpu_seconds), static_cast<rlim_t>(cpu_seconds + 1)};
    setrlimit(RLIMIT_CPU, &cpu);
    int code = 3;
    try {
      code = body();
    } catch (...) {
      code = 4;
    }
    std::fflush(nullptr);
    _exit(code);
  }
  ChildResult r;
  int status = 0;
  struct rusage ru {};
  wait4(pid, &status, 0, &ru);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.peak_mib = ru.ru_maxrss / 1024 - parent_mib;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

struct Got {
  int64_t t;
  uint32_t seq;
  std::string data;
  bool operator==(const Got& o) const {
    return std::tie(t, seq, data) == std::tie(o.t, o.seq, o.data);
  }
};

// Every message in delivery order, or the error ("" when none).
std::string ReadAll(const std::string& path, std::vector<Got>* got,
                    const McapReaderOptions& o = {}) {
  McapReaderOptions opt = o;
  opt.raw_messages = true;
  auto rec = OpenMcap(path, opt);
  if (!rec.ok()) return rec.status().message();
  auto r = (*rec)->Read({}, [&](const RawMessage& m) {
    got->push_back({m.log_time_ns, m.sequence,
                    std::string(reinterpret_cast<const char*>(m.data.data()), m.data.size())});
    return Status::Ok();
  });
  return r.ok() ? "" : r.status().message();
}

// Counts the messages and checks their order without keeping them (large files): 0 when all
// `want` messages came in log-time order, 2 on an error (in *error), 5 on a wrong count/order.
int CountInOrder(const std::string& path, uint64_t want, std::string* error,
                 const McapReaderOptions& o = {}) {
  McapReaderOptions opt = o;
  opt.raw_messages = true;
  auto rec = OpenMcap(path, opt);
  if (!rec.ok()) {
    *error = rec.status().message();
    return 2;
  }
  int64_t last = INT64_MIN;
  uint64_t n = 0, bytes = 0;
  bool ordered = true;
  auto r = (*rec)->Read({}, [&](const RawMessage& m) {
    ordered = ordered && m.log_time_ns >= last;
    last = m.log_time_ns;
    bytes += m.data.size() + m.data[m.data.size() / 2];
    ++n;
    return Status::Ok();
  });
  if (!r.ok()) {
    *error = r.status().message();
    return 2;
  }
  return n == want && ordered ? 0 : 5;
}

// ---- Overlapping chunks that fit: the order and the bytes of the file written without overlap

// 300 messages at distinct times; `overlap`: message i goes to chunk i % 3 (all three chunks
// cover the whole time), else chunk i / 100 (consecutive time ranges). `reverse`: each chunk
// stores its messages in reverse time order. Message sizes vary (10 B .. 60 KiB).
std::vector<Chunk> ThreeChunks(bool overlap, bool reverse, const std::string& compression,
                               size_t big = 0) {
  std::vector<std::vector<std::tuple<uint32_t, uint64_t, std::string>>> parts(3);
  for (uint32_t i = 0; i < 300; ++i) {
    const size_t n = 10 + (i * 7919) % (big ? big : 60000);
    std::string data(n, '\0');
    for (size_t k = 0; k < n; ++k) data[k] = static_cast<char>((i * 31 + k * 7) & 0xff);
    parts[overlap ? i % 3 : i / 100].emplace_back(i, 1000 + 10 * uint64_t{i}, data);
  }
  std::vector<Chunk> chunks;
  for (auto& p : parts) {
    if (reverse) std::reverse(p.begin(), p.end());
    chunks.push_back(MakeChunk(p, compression));
  }
  return chunks;
}

TEST(McapOverlap, OverlappingChunksReadAsTheSameMessagesWrittenWithoutOverlap) {
  const fs::path dir = TempDir("golden");
  const std::string plain = (dir / "plain.mcap").string();
  WriteFile(plain, File(ThreeChunks(false, false, "zstd")));
  std::vector<Got> want;
  ASSERT_EQ(ReadAll(plain, &want), "");
  ASSERT_EQ(want.size(), 300u);
  for (size_t i = 0; i < want.size(); ++i) ASSERT_EQ(want[i].seq, i);  // in time order
  for (const std::string compression : {"zstd", ""}) {
    for (const bool reverse : {false, true}) {
      for (const bool summary : {false, true}) {
        SCOPED_TRACE(compression + (reverse ? " reversed" : "") + (summary ? " indexed" : ""));
        const std::string f = (dir / "overlap.mcap").string();
        WriteFile(f, File(ThreeChunks(true, reverse, compression), summary));
        std::vector<Got> got;
        EXPECT_EQ(ReadAll(f, &got), "");
        EXPECT_TRUE(got == want) << got.size() << " messages";
        // With a budget too small to hold the three chunks whole (3 × ~3 MiB): chunks in
        // time order are streamed; chunks out of order need all three held, so are refused.
        McapReaderOptions tight;
        tight.max_held_chunk_bytes = 5ull << 20;
        got.clear();
        const std::string err = ReadAll(f, &got, tight);
        if (reverse) {
          EXPECT_NE(err.find(f + ": byte "), std::string::npos) << err;
          EXPECT_NE(err.find("out of log-time order"), std::string::npos) << err;
          EXPECT_NE(err.find("max_held_chunk_bytes 5242880"), std::string::npos) << err;
          EXPECT_NE(err.find("--max-chunk-mib"), std::string::npos) << err;
          EXPECT_EQ(err.find('\n'), std::string::npos) << err;
        } else {
          EXPECT_EQ(err, "");
          EXPECT_TRUE(got == want) << got.size() << " messages";
        }
      }
    }
  }
}

// Three chunks of 24 MiB each (1 MiB messages), covering the same time: streamed, they read
// in time order within a budget of 40 MiB (held whole they would need 72 MiB) and a small
// peak; stored out of time order, they must be held whole and are refused under it.
TEST(McapOverlap, OverlappingChunksAreStreamedWithinTheBudget) {
  const fs::path dir = TempDir("streamed");
  for (const bool reverse : {false, true}) {
    std::vector<Chunk> chunks;
    for (uint32_t k = 0; k < 3; ++k) {
      std::vector<std::tuple<uint32_t, uint64_t, std::string>> m;
      for (uint32_t i = 0; i < 24; ++i) {
        m.emplace_back(k * 100 + i, 1000 + 3 * i + k, std::string(1 << 20, static_cast<char>(k)));
      }
      if (reverse) std::reverse(m.begin(), m.end());
      chunks.push_back(MakeChunk(m));
    }
    for (const bool summary : {false, true}) {
      SCOPED_TRACE(std::string(reverse ? "reversed" : "in order") + (summary ? ", indexed" : ""));
      const std::string path = (dir / "overlap.mcap").string();
      WriteFile(path, File(chunks, summary));
      ASSERT_LT(fs::file_size(path), 1u << 20);
      McapReaderOptions o;
      o.max_held_chunk_bytes = 40ull << 20;
      std::string error;
      const ChildResult r = InChild([&]() { return CountInOrder(path, 72, &error, o); });
      EXPECT_EQ(r.code, reverse ? 2 : 0);
      if (kBoundPeak) {
        EXPECT_LT(r.peak_mib, 60) << "peak resident set of the reading process (MiB)";
      }
      const int code = CountInOrder(path, 72, &error, o);
      EXPECT_EQ(code, reverse ? 2 : 0) << error;
      if (reverse) {
        EXPECT_NE(error.find("max_held_chunk_bytes 41943040"), std::string::npos) << error;
        o.max_held_chunk_bytes = 100ull << 20;
        EXPECT_EQ(CountInOrder(path, 72, &error, o), 0) << error;
      }
    }
  }
  McapReaderOptions bad;
  bad.max_held_chunk_bytes = 1000;
  EXPECT_NE(bad.Validate().find("max_held_chunk_bytes"), std::string::npos);
}

// ---- The crafted files of issue #22 (item 3), with the default budget (1 GiB) --------------

// One, two and three zstd chunks that each hold (and declare) 1 GiB of 1 MiB messages, all
// covering the same time (≈ 52 KB each on disk): read whole, in time order, in seconds, with
// a window per chunk — not 1-3 GiB. Scanned (no summary) and indexed.
TEST(McapHostile, OneToThreeOverlappingGibChunksAreStreamed) {
  const fs::path dir = TempDir("gib");
  std::vector<Chunk> chunks;
  for (uint64_t k = 0; k < 3; ++k) chunks.push_back(Zstd1GiB(1024, 1000, k));
  ASSERT_LT(chunks[0].compressed.size(), 200000u);
  for (size_t n = 1; n <= 3; ++n) {
    for (const bool summary : {false, true}) {
      SCOPED_TRACE(std::to_string(n) + (summary ? " indexed" : " scanned"));
      const std::string path = (dir / ("gib" + std::to_string(n) + ".mcap")).string();
      WriteFile(path, File(std::vector<Chunk>(chunks.begin(), chunks.begin() + n), summary));
      std::string error;
      const ChildResult r = InChild([&]() { return CountInOrder(path, 1024 * n, &error); }, 60);
      EXPECT_EQ(r.code, 0) << "exit " << r.code << " after " << r.seconds << " s";
      if (kBoundPeak) {
        EXPECT_LT(r.peak_mib, 100) << "peak resident set of the reading process (MiB)";
      }
    }
  }
}

// Three chunks covering the same time, each one message of 1 GiB (zeros: 34 KB on disk): a
// record that cannot be held within the budget is refused when its header is read, before
// its data is decompressed: one line naming the file, the chunk and the option, in well
// under a second of CPU and little memory.
TEST(McapHostile, ChunkOfOneGibMessageIsRefusedBeforeItsData) {
  const fs::path dir = TempDir("gib_message");
  const Chunk c = Zstd1GiB(1, 1000, 0);
  for (const bool summary : {false, true}) {
    SCOPED_TRACE(summary ? "indexed" : "scanned");
    const std::string path = (dir / "one.mcap").string();
    WriteFile(path, File({c, c, c}, summary));
    const size_t first_chunk = kMagic.size() + Header().size() + Channel().size();
    std::string error;
    const ChildResult r = InChild([&]() { return CountInOrder(path, 3, &error); }, 10);
    EXPECT_EQ(r.code, 2) << "exit " << r.code << " after " << r.seconds << " s";
    if (kBoundPeak) {
      EXPECT_LT(r.peak_mib, 100) << "peak resident set of the reading process (MiB)";
    }
    EXPECT_EQ(CountInOrder(path, 3, &error), 2);
    EXPECT_EQ(error.find(path + ": byte " + std::to_string(first_chunk) + ": chunk at byte " +
                         std::to_string(first_chunk)),
              0u)
        << error;
    EXPECT_NE(error.find("Message record of 1073741815 bytes"), std::string::npos) << error;
    EXPECT_NE(error.find("max_held_chunk_bytes 1073741824"), std::string::npos) << error;
    EXPECT_NE(error.find("--max-chunk-mib"), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

// Chunks that declare 1 GiB but hold 2.8 KB (one, and three covering the same time): no
// buffer of the declared size is allocated; refused at once naming the chunk and the sizes.
TEST(McapHostile, ChunksThatDeclareMoreThanTheyHoldAllocateWhatTheyHold) {
  const fs::path dir = TempDir("lying_chunks");
  std::vector<std::tuple<uint32_t, uint64_t, std::string>> m;
  for (uint32_t i = 0; i < 90; ++i) m.emplace_back(i, 10 + i, std::string(1, 'x'));
  const Chunk c = MakeChunk(m);
  ASSERT_LT(c.records.size(), 3000u);
  ASSERT_GT(c.records.size(), 2700u);
  const size_t first_chunk = kMagic.size() + Header().size() + Channel().size();
  for (const size_t n : {size_t{1}, size_t{3}}) {
    for (const bool summary : {false, true}) {
      SCOPED_TRACE(std::to_string(n) + (summary ? " indexed" : " scanned"));
      const std::string path = (dir / "lying.mcap").string();
      WriteFile(path, File(std::vector<Chunk>(n, c), summary,
                           std::vector<uint64_t>(n, uint64_t{1} << 30)));
      std::string error;
      const ChildResult r = InChild([&]() { return CountInOrder(path, 90 * n, &error); }, 5);
      EXPECT_EQ(r.code, 2) << "exit " << r.code << " after " << r.seconds << " s";
      if (kBoundPeak) {
        EXPECT_LT(r.peak_mib, 30) << "peak resident set of the reading process (MiB)";
      }
      EXPECT_EQ(CountInOrder(path, 90 * n, &error), 2);
      EXPECT_EQ(error.find(path + ": byte " + std::to_string(first_chunk) + ": chunk at byte " +
                           std::to_string(first_chunk)),
                0u)
          << error;
      EXPECT_NE(error.find("decompressed to " + std::to_string(c.records.size()) +
                           " bytes, the chunk says 1073741824"),
                std::string::npos)
          << error;
    }
  }
}

// A chunk whose records (6 MiB each) cannot be held within the budget (4 MiB): one line
// naming the option to raise; with 16 MiB it reads.
TEST(McapHostile, RecordLargerThanTheBudgetNamesTheOption) {
  const fs::path dir = TempDir("large_record");
  std::vector<std::tuple<uint32_t, uint64_t, std::string>> m;
  for (uint32_t i = 0; i < 4; ++i) m.emplace_back(i, 10 + i, std::string(6u << 20, 'y'));
  for (const std::string compression : {"zstd", ""}) {
    SCOPED_TRACE(compression);
    const std::string path = (dir / "large.mcap").string();
    WriteFile(path, File({MakeChunk(m, compression)}));
    McapReaderOptions o;
    o.max_held_chunk_bytes = 4ull << 20;
    std::string error;
    EXPECT_EQ(CountInOrder(path, 4, &error, o), 2);
    EXPECT_NE(error.find("Message record of 6291478 bytes"), std::string::npos) << error;
    EXPECT_NE(error.find("max_held_chunk_bytes 4194304"), std::string::npos) << error;
    EXPECT_NE(error.find("raise it with --max-chunk-mib"), std::string::npos) << error;
    o.max_held_chunk_bytes = 16ull << 20;
    EXPECT_EQ(CountInOrder(path, 4, &error, o), 0) << error;
  }
}

}  // namespace
}  // namespace heed::recording
