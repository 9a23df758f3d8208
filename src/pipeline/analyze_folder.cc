#include "heed/pipeline/analyze_folder.h"

#include <cmath>
#include <filesystem>
#include <thread>

#include "heed/core/memory.h"
#include "heed/io/drive_folder.h"

namespace heed::pipeline {
namespace fs = std::filesystem;

Result<attention::DriveAnalysis> AnalyzeDriveFolder(const std::string& folder,
                                                    const std::vector<Site>& sites,
                                                    const attention::AnalysisOptions& options) {
  auto meta = io::ReadDriveMeta(folder);
  if (!meta) return meta.status();
  const fs::path dir(folder);
  auto ego = io::ReadEgoCsv((dir / "ego.csv").string());
  if (!ego) return ego.status();
  const attention::CaseIndex index(*meta, *ego, sites);
  const unsigned hc = std::thread::hardware_concurrency();
  const size_t parts = hc == 0 ? 1 : std::min<size_t>(hc, 8);
  // head.csv streamed: step 1 of the conditioning and the head samples per case on the fly.
  // The state of each part is written row by row on its own thread: every part's state is
  // padded to whole cache lines, as side by side they shared lines and two threads ran slower
  // than one (false sharing; docs/benchmarks.md).
  attention::ConditionedHead no_head;
  struct HeadPart {
    std::vector<double> t, y;
    std::vector<double> pitched, down;  // Method::kHeed: samples with a pitch, looking down
  };
  std::vector<CacheLinePadded<HeadPart>> head(parts);
  std::vector<CacheLinePadded<attention::CaseMetricsAccumulator>> head_acc;
  head_acc.reserve(parts);
  for (size_t k = 0; k < parts; ++k) {
    head_acc.emplace_back(index, meta->eye_point_m, no_head, options.gaze, false);
  }
  const std::string head_path = (dir / "head.csv").string();
  // Reserved once (part 0 for the whole file, as the others are appended to it): growing and
  // copying them would touch twice the memory, and fresh pages are costly (docs/benchmarks.md).
  auto reserve = [&](size_t rows) {
    for (size_t k = 0; k < parts; ++k) {
      const size_t want = k == 0 ? rows : rows / parts * 5 / 4;
      head[k].value.t.reserve(want);
      head[k].value.y.reserve(want);
    }
  };
  const bool heed_method = options.method == attention::Method::kHeed;
  auto head_rows = io::StreamHeadCsv(
      head_path, parts,
      [&](size_t part, const HeadSample& h, uint32_t) {
        HeadPart& hp = head[part].value;
        // Head samples per case are for audits (detections.csv) only: skip the cost otherwise.
        if (options.keep_detections) head_acc[part].value.AddHeadSample(h.t);
        if (heed_method && !std::isnan(h.pitch_deg)) {
          hp.pitched.push_back(h.t);
          if (h.pitch_deg < options.evidence.head_down_pitch_deg) hp.down.push_back(h.t);
        }
        if (attention::KeptByStep1(h, options.head)) {
          hp.t.push_back(h.t);
          hp.y.push_back(h.yaw_deg);
        }
      },
      reserve);
  if (!head_rows) return head_rows.status();
  size_t n_head = 0;
  for (size_t n : head_rows->rows_per_part) n_head += n;
  HeadPart& h0 = head[0].value;
  for (size_t k = 1; k < parts; ++k) {
    const HeadPart& hk = head[k].value;
    h0.t.insert(h0.t.end(), hk.t.begin(), hk.t.end());
    h0.y.insert(h0.y.end(), hk.y.begin(), hk.y.end());
    head_acc[0].value.Merge(std::move(head_acc[k].value), 0);
    h0.pitched.insert(h0.pitched.end(), hk.pitched.begin(), hk.pitched.end());
    h0.down.insert(h0.down.end(), hk.down.begin(), hk.down.end());
  }
  const attention::ConditionedHead conditioned =
      attention::ConditionStep1Samples(std::move(h0.t), std::move(h0.y), n_head, options.head);
  // objects.csv streamed into one accumulator per part of the file.
  std::vector<CacheLinePadded<attention::CaseMetricsAccumulator>> acc;
  acc.reserve(parts);
  for (size_t k = 0; k < parts; ++k) {
    acc.emplace_back(index, meta->eye_point_m, conditioned, options.gaze,
                     options.NeedsDetections());
  }
  auto streamed = io::StreamObjectsCsv((dir / "objects.csv").string(), parts,
                                       [&acc](size_t part, const Detection& d, uint32_t row) {
                                         acc[part].value.AddDetection(d, row);
                                       });
  if (!streamed) return streamed.status();
  attention::CaseMetricsAccumulator& acc0 = acc[0].value;
  acc0.Merge(std::move(head_acc[0].value), 0);
  uint32_t offset = 0;
  for (size_t k = 1; k < streamed->rows_per_part.size(); ++k) {
    offset += static_cast<uint32_t>(streamed->rows_per_part[k - 1]);
    acc0.Merge(std::move(acc[k].value), offset);
  }
  const std::vector<size_t> head_samples = acc0.head_samples();
  std::vector<attention::CaseMetricsResult> metrics = acc0.Finish();

  attention::DriveAnalysis out;
  attention::DriveSummary& s = out.summary;
  s.drive = meta->drive;
  s.driver = meta->driver;
  s.source = folder;
  s.n_head_rows = conditioned.n_input;
  s.n_head_invalid = conditioned.n_invalid;
  s.n_head_outliers = conditioned.n_outliers;
  for (size_t n : streamed->rows_per_part) s.n_object_rows += n;
  s.n_unknown_class_rows = streamed->unknown_rows;
  s.n_cases = index.cases().size();
  out.cases = attention::AssembleCaseResults(index, head_samples, std::move(metrics));
  if (heed_method) {
    const attention::HeadContext ctx(std::move(h0.down), std::move(h0.pitched), conditioned, *ego,
                                     options.evidence);
    attention::AddEvidence(*ego, ctx, options, &out.cases);
  }
  return out;
}

}  // namespace heed::pipeline
