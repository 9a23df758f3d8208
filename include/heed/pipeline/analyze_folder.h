// The edge where drive folders meet the method: reads one drive folder and computes its cases
// and metrics (docs/method.md M2-M7) with objects.csv streamed, never held in memory, on all cores.
#pragma once

#include <string>
#include <vector>

#include "heed/attention/analysis.h"
#include "heed/core/status.h"

namespace heed::pipeline {

Result<attention::DriveAnalysis> AnalyzeDriveFolder(const std::string& folder,
                                                    const std::vector<Site>& sites,
                                                    const attention::AnalysisOptions& options);

}  // namespace heed::pipeline
