// The analysis outputs of docs/method.md M9 as text: cases.csv and drivers.csv (paper Table II).
#pragma once

#include <string>
#include <vector>

#include "heed/attention/analysis.h"

namespace heed::report {

// cases.csv: one row per case, columns exactly as docs/method.md M9.
std::string CasesCsv(const std::vector<attention::CaseResult>& cases,
                     const std::vector<attention::CaseLabels>& labels);

// detections.csv: one row per detection of every case, with its gaze zone (M4/M5), for audits.
std::string DetectionsCsv(const std::vector<attention::CaseResult>& cases);

// Method::kHeed: cases_evidence.csv (one row per case) and objects_attention.csv (one row per
// road user of each case).
std::string CasesEvidenceCsv(const std::vector<attention::CaseResult>& cases);
std::string ObjectsAttentionCsv(const std::vector<attention::CaseResult>& cases);

struct DriverTable {
  int max_lap = 0;
  std::vector<std::string> drivers;             // sorted
  std::vector<std::vector<std::string>> cells;  // [driver][lap-1]: regular|low|insufficient|""
};

// A lap is low when any of its eligible cases is low, regular when it has eligible cases and
// none is low, insufficient when it only has ineligible cases, empty when it has no case.
DriverTable BuildDriverTable(const std::vector<attention::CaseResult>& cases,
                             const std::vector<attention::CaseLabels>& labels);
std::string DriversCsv(const DriverTable& table);
// Fixed-width text rendering for the terminal.
std::string FormatDriverTable(const DriverTable& table);

}  // namespace heed::report
