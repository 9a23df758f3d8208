// A study: each input analysed (M3-M7), then all of them classified together (M8), and the files
// `heed analyze` writes.
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "heed/io/model_json.h"
#include "heed/pipeline/analyze_folder.h"
#include "heed/pipeline/pipeline.h"

namespace heed::pipeline {
namespace {

const auto kProcessStart = std::chrono::steady_clock::now();

// A drive name already used by an earlier input: the error `heed analyze` gives.
Status CheckDriveName(const AnalyzedInput& in, std::set<std::string>* names) {
  if (names->insert(in.analysis.summary.drive).second) return {};
  return InvalidInput(fmt::format(
      "{}: drive name '{}' is used by another drive folder (set 'drive' in drive.yaml)", in.path,
      in.analysis.summary.drive));
}

}  // namespace

void TimingStage(const char* what) {
  static const bool timing = std::getenv("HEED_TIMING") != nullptr;
  if (!timing) return;
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - kProcessStart)
          .count();
  fmt::print(stderr, "timing: {:8.2f} ms  {}\n", ms, what);
}

Result<AnalyzedInput> AnalyzeInput(const std::string& path, const StudyInputs& study,
                                   const attention::AnalysisOptions& options) {
  AnalyzedInput out;
  out.path = path;
  if (IsRecordingInput(path)) {
    auto d = ReadRecordingInput(path, study, Roles::kAll);
    if (!d) return d.status();
    out.warnings = std::move(d->warnings);
    out.analysis = attention::AnalyzeDrive(d->drive, study.sites, options);
  } else {
    auto a = AnalyzeDriveFolder(path, study.sites, options);
    if (!a) return a.status();
    out.analysis = std::move(*a);
  }
  return out;
}

Result<StudyResult> ClassifyStudy(std::vector<AnalyzedInput> inputs, const StudyInputs& study,
                                  const attention::AnalysisOptions& options,
                                  const attention::CascadeModel* model) {
  StudyResult r;
  std::set<std::string> names;
  for (AnalyzedInput& in : inputs) {
    HEED_RETURN_IF_ERROR(CheckDriveName(in, &names));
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
  TimingStage("classified");
  return r;
}

Result<StudyResult> AnalyzeStudy(const std::vector<std::string>& inputs, const StudyInputs& study,
                                 const attention::AnalysisOptions& options,
                                 const attention::CascadeModel* model) {
  auto log = [&](const std::string& msg) {
    if (study.options.progress) fmt::print(stderr, "{}\n", msg);
  };
  std::vector<AnalyzedInput> analyzed;
  analyzed.reserve(inputs.size());
  std::set<std::string> names;
  const size_t n = inputs.size();
  for (size_t i = 0; i < n; ++i) {
    log(fmt::format("[{}/{}] reading {}", i + 1, n, inputs[i]));
    auto a = AnalyzeInput(inputs[i], study, options);
    if (!a) return a.status();
    TimingStage("drive read and analysed");
    // A duplicate name stops the study before the next input is read.
    HEED_RETURN_IF_ERROR(CheckDriveName(*a, &names));
    const attention::DriveSummary& s = a->analysis.summary;
    log(fmt::format("[{}/{}] {}: {} head rows ({} invalid, {} outliers), {} detections, {} case(s)",
                    i + 1, n, s.drive, s.n_head_rows, s.n_head_invalid, s.n_head_outliers,
                    s.n_object_rows, s.n_cases));
    analyzed.push_back(std::move(*a));
  }
  return ClassifyStudy(std::move(analyzed), study, options, model);
}

Result<StudyResult> AnalyzeStudy(const std::vector<std::string>& inputs,
                                 const InputOptions& input_options,
                                 const attention::AnalysisOptions& options,
                                 const attention::CascadeModel* model) {
  auto study = ReadStudyInputs(input_options, inputs);
  if (!study) return study.status();
  return AnalyzeStudy(inputs, *study, options, model);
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
  // What was analysed, so that `heed report` can find the drives and sites again.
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

}  // namespace heed::pipeline
