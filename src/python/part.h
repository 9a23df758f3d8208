// A part of a fleet run (issue #21): one input's analysis (its cases with their metrics, the
// per-detection gaze and the --method heed evidence, its summary and warnings) as bytes, so that
// a Dask worker can compute it and the client can keep it under DIR/parts/ and classify the
// study from it exactly as `heed analyze` would from memory. Doubles are stored bit for bit.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "heed/attention/analysis.h"
#include "heed/core/status.h"

namespace heed::python {

// One input analysed (the pipeline's AnalyzedInput).
struct Part {
  std::string path;  // the input as given
  attention::DriveAnalysis analysis;
  std::vector<std::string> warnings;
};

std::string PartToBytes(const Part& part);
// Bad input naming `what` (e.g. the part file) when the bytes are not a whole part of this
// format version.
Result<Part> PartFromBytes(std::string_view bytes, const std::string& what);

}  // namespace heed::python
