// TEMPORARY (until the pipeline of issue #26 is merged): see compat.h. The bodies are
// `heed analyze`'s (src/cli/analyze.cc) for drive folders.
#include "src/python/compat.h"

#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "heed/io/drive_folder.h"
#include "heed/io/model_json.h"
#include "heed/pipeline/analyze_folder.h"
#include "heed/recording/recording.h"

namespace heed::python::compat {

bool IsRecordingInput(const std::string& path) { return recording::IsRecordingPath(path); }

Result<StudyInputs> ReadStudyInputs(const InputOptions& options,
                                    const std::vector<std::string>& inputs) {
  StudyInputs study;
  study.options = options;
  if (!options.sites_path.empty()) {
    auto s = io::ReadSitesGeoJson(options.sites_path);
    if (!s) return s.status();
    study.sites = std::move(*s);
  }
  for (const auto& in : inputs) {
    if (IsRecordingInput(in)) {
      return InvalidInput(in + ": recordings are not readable by this build of the module yet");
    }
  }
  return study;
}

Result<OpenedDrive> OpenDrive(const std::string& path, const StudyInputs& study) {
  (void)study;
  if (IsRecordingInput(path)) {
    return InvalidInput(path + ": recordings are not readable by this build of the module yet");
  }
  OpenedDrive out;
  auto d = io::ReadDriveFolder(path);
  if (!d) return d.status();
  out.drive = std::move(*d);
  return out;
}

Result<AnalyzedInput> AnalyzeInput(const std::string& path, const StudyInputs& study,
                                   const attention::AnalysisOptions& options) {
  if (IsRecordingInput(path)) {
    return InvalidInput(path + ": recordings are not readable by this build of the module yet");
  }
  AnalyzedInput out;
  out.path = path;
  auto a = pipeline::AnalyzeDriveFolder(path, study.sites, options);
  if (!a) return a.status();
  out.analysis = std::move(*a);
  return out;
}

Result<StudyResult> ClassifyStudy(std::vector<AnalyzedInput> inputs, const StudyInputs& study,
                                  const attention::AnalysisOptions& options,
                                  const attention::CascadeModel* model) {
  StudyResult r;
  std::set<std::string> names;
  for (AnalyzedInput& in : inputs) {
    if (!names.insert(in.analysis.summary.drive).second) {
      return InvalidInput(fmt::format(
          "{}: drive name '{}' is used by another drive folder (set 'drive' in drive.yaml)",
          in.path, in.analysis.summary.drive));
    }
    attention::DriveAnalysis& a = in.analysis;
    for (auto& w : in.warnings) r.warnings.push_back(std::move(w));
    if (a.summary.n_unknown_class_rows > 0) {
      r.warnings.push_back(fmt::format("{}: {} objects.csv row(s) of unknown class ignored",
                                       in.path, a.summary.n_unknown_class_rows));
    }
    r.drives.push_back(a.summary);
    for (auto& c : a.cases) r.cases.push_back(std::move(c));
  }
  const std::string& sites_path = study.options.sites_path;
  if (!study.sites.empty()) {
    std::set<std::string> used;
    for (const auto& c : r.cases) used.insert(c.c.site);
    if (used.empty()) {
      return InvalidInput(
          fmt::format("{}: no site matches any case (no ego.csv position of any "
                      "lap lies inside a site polygon; check the map frame)",
                      sites_path));
    }
    for (const auto& s : study.sites) {
      if (!used.contains(s.name)) {
        r.warnings.push_back(fmt::format("{}: site '{}' matches no case", sites_path, s.name));
      }
    }
  }
  if (r.cases.empty()) {
    return InvalidInput("analyze: no case found (no ego.csv sample inside any lap)");
  }
  auto cls = attention::ClassifyCases(r.cases, options, model);
  if (!cls) return cls.status().WithContext("analyze: cannot classify");
  r.classification = std::move(*cls);
  r.drivers = report::BuildDriverTable(r.cases, r.classification.labels);
  return r;
}

std::vector<std::pair<std::string, std::string>> AnalysisFiles(
    const StudyResult& r, const std::vector<std::string>& inputs,
    const InputOptions& input_options, const attention::AnalysisOptions& options,
    const std::string& model_path) {
  namespace fs = std::filesystem;
  std::vector<std::pair<std::string, std::string>> files;
  size_t eligible = 0;
  for (const auto& l : r.classification.labels) eligible += l.eligible ? 1 : 0;
  files.emplace_back("cases.csv", report::CasesCsv(r.cases, r.classification.labels));
  files.emplace_back("drivers.csv", report::DriversCsv(r.drivers));
  files.emplace_back("model.json", io::ModelToJson(r.classification.model, options, eligible));
  if (options.keep_detections) files.emplace_back("detections.csv", report::DetectionsCsv(r.cases));
  if (options.method == attention::Method::kHeed) {
    files.emplace_back("cases_evidence.csv", report::CasesEvidenceCsv(r.cases));
    files.emplace_back("objects_attention.csv", report::ObjectsAttentionCsv(r.cases));
  }
  const std::string& sites = input_options.sites_path;
  const std::string& topics = input_options.topics_path;
  nlohmann::json j = {
      {"format", "heed-analysis"},
      {"version", 1},
      {"method", options.method == attention::Method::kHeed ? "heed" : "paper"},
      {"sites", sites.empty() ? std::string() : fs::absolute(sites).string()},
      {"drives", nlohmann::json::array()},
      {"topics", topics.empty() ? std::string() : fs::absolute(topics).string()},
      {"model", model_path}};
  for (const auto& d : inputs) j["drives"].push_back(fs::absolute(d).string());
  files.emplace_back("analysis.json", j.dump(2) + "\n");
  return files;
}

}  // namespace heed::python::compat
