// TEMPORARY (until the pipeline of issue #26 is merged): the subset of heed/pipeline/pipeline.h
// that the module uses, for drive folders only, with the pipeline's names and messages, so that
// the merge replaces this file by `namespace pl = heed::pipeline`.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "heed/attention/analysis.h"
#include "heed/attention/cascade.h"
#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/report/tables.h"

namespace heed::python::compat {

struct InputOptions {
  std::string topics_path;
  std::string sites_path;
  bool progress = false;
  std::string command = "analyze";
};
struct StudyInputs {
  InputOptions options;
  std::vector<Site> sites;
};
bool IsRecordingInput(const std::string& path);
Result<StudyInputs> ReadStudyInputs(const InputOptions& options,
                                    const std::vector<std::string>& inputs);
struct OpenedDrive {
  Drive drive;
  std::vector<std::string> warnings;
};
Result<OpenedDrive> OpenDrive(const std::string& path, const StudyInputs& study);
struct AnalyzedInput {
  std::string path;
  attention::DriveAnalysis analysis;
  std::vector<std::string> warnings;
};
Result<AnalyzedInput> AnalyzeInput(const std::string& path, const StudyInputs& study,
                                   const attention::AnalysisOptions& options);
struct StudyResult {
  std::vector<attention::DriveSummary> drives;
  std::vector<attention::CaseResult> cases;
  attention::StudyClassification classification;
  report::DriverTable drivers;
  std::vector<std::string> warnings;
};
Result<StudyResult> ClassifyStudy(std::vector<AnalyzedInput> inputs, const StudyInputs& study,
                                  const attention::AnalysisOptions& options,
                                  const attention::CascadeModel* model);
std::vector<std::pair<std::string, std::string>> AnalysisFiles(
    const StudyResult& result, const std::vector<std::string>& inputs,
    const InputOptions& input_options, const attention::AnalysisOptions& options,
    const std::string& model_path);

}  // namespace heed::python::compat
