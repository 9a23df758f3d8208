// The `heed` command line: subcommands analyze, simulate, demo. main() only calls RunCli.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "heed/cli/limits.h"
#include "heed/attention/analysis.h"
#include "heed/core/status.h"
#include "heed/pipeline/pipeline.h"

namespace heed::cli {

int RunCli(int argc, char** argv);

// Maps a Status to the process exit code (docs/method.md M9: non-zero on bad input).
int ExitCode(const Status& s);

struct AnalyzeRequest {
  std::vector<std::string> drive_dirs;  // drive folders or recordings (docs/method.md M10)
  std::string topics_path;              // topic map of the recordings among drive_dirs
  std::string sites_path;  // empty: each lap is one case at site "all"
  std::string out_dir;
  std::string model_path;  // empty: fit the cascade
  uint64_t seed = 0;
  bool quiet = false;
  bool write_detections = false;  // also OUT_DIR/detections.csv
  attention::AnalysisOptions options;
  RecordingLimits limits;  // the recording readers' limits (--max-chunk-mib, ...)
};

// What the analysis computed (pipeline::StudyResult: drives, cases, classification, drivers,
// warnings).
using AnalyzeReport = pipeline::StudyResult;

// Reads the drives, analyses them (pipeline::AnalyzeStudy) and writes
// OUT_DIR/{cases.csv,drivers.csv,model.json,...} (pipeline::AnalysisFiles) all or nothing.
// Progress goes to stderr unless quiet.
Result<AnalyzeReport> RunAnalysis(const AnalyzeRequest& request);

// One line per case: id, scenario, attention and the four fractions.
std::string FormatCaseSummary(const AnalyzeReport& report);

}  // namespace heed::cli
