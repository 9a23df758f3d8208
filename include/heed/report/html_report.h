// `heed report`: the paper's figures and tables as one self-contained, offline HTML file (inline
// SVG, no scripts or requests), with each figure also written as a standalone SVG file.
#pragma once

#include <string>
#include <vector>

#include "heed/core/status.h"

namespace heed::report {

struct ReportOptions {
  size_t max_points = 1500;       // per drawn time series (display only; tables keep all)
  size_t max_case_figures = 60;   // cases that get their own top-down and angle figures
  std::string Validate() const;
};

struct ReportSummary {
  size_t bytes = 0;
  size_t cases = 0;
  size_t drives = 0;     // drives whose time series were drawn
  size_t figures = 0;
  std::string figures_dir;
};

// Reads ANALYSIS_DIR (cases.csv, drivers.csv, model.json, analysis.json) and, for the time-series
// figures, the drive folders named in analysis.json (or `drive_dirs` when given), and writes
// `out_html` plus its figures folder, all or nothing.
Result<ReportSummary> WriteHtmlReport(const std::string& analysis_dir,
                                      const std::vector<std::string>& drive_dirs,
                                      const std::string& out_html, const ReportOptions& options);

}  // namespace heed::report
