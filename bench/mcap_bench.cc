// MCAP read throughput (docs/benchmarks.md, "MCAP"): a ≈210 MB ROS 2 recording written once
// by heed's writer (1 MiB chunks: none / lz4 / zstd) into the temp folder, then opened and read
// whole from the page cache, every message passed to a sink that touches its bytes.
// bytes_per_second counts the file's bytes; msg_MBps the uncompressed message bytes;
// peak_rss_MB is the process's peak resident set (ru_maxrss) after the reads: the reader holds
// a chunk at a time, so it stays near the writer's and the benchmark's own footprint, not the
// file size. Run: build/release/heed_bench --benchmark_filter=Mcap
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "heed/recording/mcap.h"
#include "heed/recording/mcap_writer.h"

namespace {

using namespace heed::recording;  // NOLINT(google-build-using-namespace)

constexpr int kPointMessages = 12000;  // 16 KiB each: ≈197 MB
constexpr size_t kPointBytes = 16384;
constexpr int kPoseMessages = 60000;   // 200 B each: 12 MB

// `summary` false: no summary, so the reader scans the file at open and streams its chunks.
std::string BenchFile(const std::string& compression, bool summary = true) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("heed_mcap_bench_" + (compression.empty() ? "none" : compression) +
                             (summary ? "" : "_scan") + ".mcap"))
                               .string();
  if (std::filesystem::exists(path)) return path;
  McapWriterOptions o;
  o.compression = compression;
  o.summary = summary;
  auto w = McapWriter::Create(path, o);
  if (!w.ok()) {
    std::fprintf(stderr, "%s\n", w.status().message().c_str());
    std::abort();
  }
  const uint16_t s1 = *(*w)->AddSchema("sensor_msgs/msg/PointCloud2", "uint8[] data\n");
  const uint16_t s2 = *(*w)->AddSchema("geometry_msgs/msg/Point", "float64 x\nfloat64 y\n");
  const uint16_t points = *(*w)->AddChannel("/points", s1);
  const uint16_t pose = *(*w)->AddChannel("/pose", s2);
  std::mt19937 rng(3);
  std::vector<uint8_t> cloud(kPointBytes), small(200);
  int p = 0;
  for (int i = 0; i < kPoseMessages; ++i) {
    const int64_t t = 1'700'000'000'000'000'000 + int64_t{i} * 10'000'000;  // 100 Hz
    for (size_t k = 0; k < small.size(); ++k) small[k] = static_cast<uint8_t>(rng() & 0x0f);
    (void)(*w)->Write(pose, t, small);
    if (i % 5 == 0 && p < kPointMessages) {  // 20 Hz: sensor-like bytes (smooth + noise)
      for (size_t k = 0; k < cloud.size(); ++k) {
        cloud[k] = static_cast<uint8_t>(64 + 60 * std::sin(0.001 * (k + 97 * p)) + (rng() & 7));
      }
      (void)(*w)->Write(points, t + 3, cloud);
      ++p;
    }
  }
  auto closed = (*w)->Close();
  if (!closed.ok()) std::abort();
  return path;
}

double PeakRssMb() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

void BM_McapRead(benchmark::State& state, const std::string& compression, bool summary) {
  const std::string path = BenchFile(compression, summary);
  const double file_bytes = static_cast<double>(std::filesystem::file_size(path));
  uint64_t message_bytes = 0, messages = 0, checksum = 0;
  for (auto _ : state) {
    auto rec = OpenMcap(path);
    if (!rec.ok()) {
      state.SkipWithError(rec.status().message().c_str());
      return;
    }
    message_bytes = 0;
    auto r = (*rec)->Read({}, [&](const RawMessage& m) {
      message_bytes += m.data.size();
      checksum += m.data[m.data.size() / 2];
      return heed::Status::Ok();
    });
    if (!r.ok()) {
      state.SkipWithError(r.status().message().c_str());
      return;
    }
    messages = r->messages;
  }
  benchmark::DoNotOptimize(checksum);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * file_bytes));
  state.counters["file_MB"] = file_bytes / 1e6;
  state.counters["messages"] = static_cast<double>(messages);
  state.counters["msg_MBps"] = benchmark::Counter(
      static_cast<double>(message_bytes) * static_cast<double>(state.iterations()) / 1e6,
      benchmark::Counter::kIsRate);
  state.counters["peak_rss_MB"] = PeakRssMb();
}

BENCHMARK_CAPTURE(BM_McapRead, none, std::string(""), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_McapRead, lz4, std::string("lz4"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_McapRead, zstd, std::string("zstd"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// Scanned at open, chunks streamed (mcap_chunk_stream.h).
BENCHMARK_CAPTURE(BM_McapRead, zstd_scan, std::string("zstd"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_McapRead, none_scan, std::string(""), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
