// Micro-benchmarks of the hot steps (Google Benchmark): CSV parsing, M3 conditioning, M5 zones.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <filesystem>
#include <random>

#include "heed/attention/analysis.h"
#include "heed/core/memory.h"
#include "heed/attention/conditioning.h"
#include "heed/attention/gaze.h"
#include "heed/io/drive_folder.h"

namespace {

std::vector<heed::HeadSample> MakeHead(size_t n) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 1.5);
  std::vector<heed::HeadSample> h(n);
  for (size_t i = 0; i < n; ++i) {
    h[i].t = 1.6e9 + static_cast<double>(i) / 30.0;
    h[i].yaw_deg = 20.0 * std::sin(static_cast<double>(i) / 90.0) + noise(rng);
  }
  return h;
}

void BM_ConditionHeadYaw(benchmark::State& state) {
  const auto head = MakeHead(static_cast<size_t>(state.range(0)));
  heed::attention::HeadConditioningOptions o;
  for (auto _ : state) {
    auto c = heed::attention::ConditionHeadYaw(head, o);
    benchmark::DoNotOptimize(c.yaw_rad.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_ConditionHeadYaw)->Arg(30 * 60)->Arg(30 * 600)->Arg(30 * 3600);

void BM_ClassifyGaze(benchmark::State& state) {
  heed::attention::GazeOptions o;
  heed::Detection d;
  d.cls = heed::ObjectClass::kVehicle;
  d.x_m = 10;
  d.y_m = 2;
  double yaw = 0.0;
  for (auto _ : state) {
    const auto a = heed::attention::ComputeAngles(d, {1.2, -0.35}, o);
    benchmark::DoNotOptimize(heed::attention::ClassifyGaze(a, yaw, o));
    yaw += 1e-4;
  }
}
BENCHMARK(BM_ClassifyGaze);

void BM_ReadObjectsCsv(benchmark::State& state) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "heed_bench_objects.csv").string();
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fprintf(f, "t,id,class,x_m,y_m,width_m,length_m\n");
    for (long i = 0; i < state.range(0); ++i) {
      std::fprintf(f, "%.4f,%ld,car,%.3f,%.3f,1.80,4.50\n", 1.6e9 + static_cast<double>(i) / 150.0,
                   i % 40, 5.0 + static_cast<double>(i % 30), -3.0 + static_cast<double>(i % 7));
    }
    std::fclose(f);
  }
  for (auto _ : state) {
    size_t unknown = 0;
    auto r = heed::io::ReadObjectsCsv(path, &unknown);
    benchmark::DoNotOptimize(r.ok());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadObjectsCsv)->Arg(1000000);

}  // namespace



// Stages on a real drive folder: set HEED_BENCH_DRIVE (e.g. a `heed simulate --hours 1` drive)
// and HEED_BENCH_SITES.
namespace {

const char* DriveDir() { return std::getenv("HEED_BENCH_DRIVE"); }

void BM_StageReadHead(benchmark::State& state) {
  if (DriveDir() == nullptr) return state.SkipWithError("HEED_BENCH_DRIVE is not set");
  const std::string p = std::string(DriveDir()) + "/head.csv";
  for (auto _ : state) benchmark::DoNotOptimize(heed::io::ReadHeadCsv(p).ok());
}
BENCHMARK(BM_StageReadHead)->Unit(benchmark::kMillisecond);

void BM_StageReadObjects(benchmark::State& state) {
  if (DriveDir() == nullptr) return state.SkipWithError("HEED_BENCH_DRIVE is not set");
  const std::string p = std::string(DriveDir()) + "/objects.csv";
  size_t unknown = 0;
  for (auto _ : state) benchmark::DoNotOptimize(heed::io::ReadObjectsCsv(p, &unknown).ok());
}
BENCHMARK(BM_StageReadObjects)->Unit(benchmark::kMillisecond);

void BM_StageReadEgo(benchmark::State& state) {
  if (DriveDir() == nullptr) return state.SkipWithError("HEED_BENCH_DRIVE is not set");
  const std::string p = std::string(DriveDir()) + "/ego.csv";
  for (auto _ : state) benchmark::DoNotOptimize(heed::io::ReadEgoCsv(p).ok());
}
BENCHMARK(BM_StageReadEgo)->Unit(benchmark::kMillisecond);

void BM_StageAnalyzeDrive(benchmark::State& state) {
  if (DriveDir() == nullptr) return state.SkipWithError("HEED_BENCH_DRIVE is not set");
  auto drive = heed::io::ReadDriveFolder(DriveDir());
  std::vector<heed::Site> sites;
  if (const char* s = std::getenv("HEED_BENCH_SITES")) sites = *heed::io::ReadSitesGeoJson(s);
  heed::attention::AnalysisOptions o;
  const auto head = heed::attention::ConditionHeadYaw(drive->head, o.head);
  for (auto _ : state) {
    benchmark::DoNotOptimize(heed::attention::AnalyzeDrive(*drive, head, sites, o).cases.size());
  }
}
BENCHMARK(BM_StageAnalyzeDrive)->Unit(benchmark::kMillisecond);

// The same with --method heed: M6 + M7 and the evidence stage (fixations, the head's
// calibration, their content, the timing components).
void BM_StageAnalyzeDriveHeed(benchmark::State& state) {
  if (DriveDir() == nullptr) return state.SkipWithError("HEED_BENCH_DRIVE is not set");
  auto drive = heed::io::ReadDriveFolder(DriveDir());
  std::vector<heed::Site> sites;
  if (const char* s = std::getenv("HEED_BENCH_SITES")) sites = *heed::io::ReadSitesGeoJson(s);
  heed::attention::AnalysisOptions o;
  o.method = heed::attention::Method::kHeed;
  const auto head = heed::attention::ConditionHeadYaw(drive->head, o.head);
  for (auto _ : state) {
    benchmark::DoNotOptimize(heed::attention::AnalyzeDrive(*drive, head, sites, o).cases.size());
  }
}
BENCHMARK(BM_StageAnalyzeDriveHeed)->Unit(benchmark::kMillisecond);

void BM_StageConditionHead(benchmark::State& state) {
  if (DriveDir() == nullptr) return state.SkipWithError("HEED_BENCH_DRIVE is not set");
  auto head = heed::io::ReadHeadCsv(std::string(DriveDir()) + "/head.csv");
  for (auto _ : state) {
    benchmark::DoNotOptimize(heed::attention::ConditionHeadYaw(*head, {}).t.size());
  }
}
BENCHMARK(BM_StageConditionHead)->Unit(benchmark::kMillisecond);

}  // namespace
// The heap set up as the heed CLI sets it (core/memory.h), so stages measure what heed runs.
int main(int argc, char** argv) {
  heed::PrepareHeap();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
