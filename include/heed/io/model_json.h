// model.json (docs/method.md M8/M9): the fitted cascade, saved and loaded.
#pragma once

#include <string>

#include "heed/attention/analysis.h"
#include "heed/core/status.h"

namespace heed::io {

std::string ModelToJson(const attention::CascadeModel& model,
                        const attention::AnalysisOptions& options, size_t n_cases_fitted);
Result<attention::CascadeModel> ModelFromJson(const std::string& text, const std::string& path);
Result<attention::CascadeModel> ReadModelJson(const std::string& path);

}  // namespace heed::io
