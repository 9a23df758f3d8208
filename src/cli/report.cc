#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/cli/recording.h"
#include "heed/io/output_dir.h"
#include "heed/pipeline/pipeline.h"
#include "heed/report/html_report.h"

namespace heed::cli {
namespace {
namespace fs = std::filesystem;

// Removes a folder when it goes out of scope.
struct TempDir {
  std::string path;
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};

// The drives of the report as folders: a recording among them (an analysis of recordings,
// docs/method.md M10) is converted with the topic map analysis.json records into a drive folder
// under `tmp`, exactly as `heed ingest` writes it.
Result<std::vector<std::string>> DriveFolders(const std::string& analysis_dir,
                                              std::vector<std::string> drives, bool quiet,
                                              TempDir* tmp) {
  std::string topics;
  const fs::path aj = fs::path(analysis_dir) / "analysis.json";
  if (fs::exists(aj)) {
    try {
      std::ifstream in(aj);
      const auto a = nlohmann::json::parse(in);
      if (drives.empty()) drives = a.at("drives").get<std::vector<std::string>>();
      topics = a.value("topics", "");
    } catch (const std::exception& e) {
      return InvalidInput(fmt::format("{}: malformed: {}", aj.string(), e.what()));
    }
  }
  bool any = false;
  for (const auto& d : drives) any = any || pipeline::IsRecordingInput(d);
  if (!any) return drives;
  if (topics.empty()) {
    return InvalidInput(fmt::format("{}: the analysis has recordings but records no topic map "
                                    "('topics')",
                                    aj.string()));
  }
  pipeline::InputOptions input_options;
  input_options.topics_path = topics;
  input_options.progress = !quiet;
  auto study = pipeline::ReadStudyInputs(input_options, drives);
  if (!study) return study.status();
  HEED_RETURN_IF_ERROR(InstallImageHeadIfNeeded(*study->topics));
  tmp->path = (fs::temp_directory_path() / fmt::format("heed-report-{}", getpid())).string();
  std::vector<std::string> out;
  for (size_t i = 0; i < drives.size(); ++i) {
    if (!pipeline::IsRecordingInput(drives[i])) {
      out.push_back(drives[i]);
      continue;
    }
    auto d = pipeline::ReadRecordingInput(drives[i], *study, pipeline::Roles::kAll);
    if (!d) return d.status();
    const std::string dir = (fs::path(tmp->path) / fmt::format("drive_{}", i)).string();
    io::StagedDir o(dir);
    for (const auto& [name, content] : ingest::DriveFolderFiles(*d)) {
      HEED_RETURN_IF_ERROR(o.Add(name, content));
    }
    HEED_RETURN_IF_ERROR(o.Commit());
    out.push_back(dir);
  }
  return out;
}

}  // namespace

void RegisterReport(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string analysis;
    std::vector<std::string> drives;
    std::string out;
    report::ReportOptions options;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "report",
      "Write the paper's figures and tables for an analysis as one self-contained HTML file that\n"
      "opens offline (each figure also as an SVG next to it).");
  sub->add_option("analysis", args->analysis, "Output folder of `heed analyze`")->required();
  sub->add_option("--drives", args->drives,
                  "Drive folders for the time-series figures (default: those analysed, from "
                  "analysis.json)");
  sub->add_option("--out", args->out, "The HTML file to write")->required();
  sub->add_option("--max-case-figures", args->options.max_case_figures,
                  "Cases that get a top-down and an angles figure")
      ->capture_default_str();
  sub->add_flag("-q,--quiet", args->quiet, "No summary");
  ctx.runs.emplace_back(sub, [args]() {
    const auto t0 = std::chrono::steady_clock::now();
    {
      // The page is renamed over --out with its figures folder beside it: a device, FIFO or
      // socket there is refused (never replaced), and so is an input.
      io::InputFiles inputs;
      inputs.AddFiles(args->analysis, {"analysis.json", "cases.csv", "drivers.csv", "model.json"});
      for (const auto& d : args->drives) {
        inputs.Add(d, pipeline::IsRecordingInput(d));
        inputs.AddFiles(d, {"head.csv", "objects.csv", "ego.csv", "drive.yaml"});
      }
      if (const Status st = inputs.CheckOutput(args->out, "--out"); !st.ok()) {
        return ReportError(st);
      }
      struct stat st {};
      if (::stat(args->out.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
        return ReportError(InvalidInput(fmt::format(
            "--out {}: is not a regular file (a report is an HTML file with a figures folder "
            "beside it; give a file path)",
            args->out)));
      }
    }
    TempDir tmp;
    auto drives = DriveFolders(args->analysis, args->drives, args->quiet, &tmp);
    if (!drives) return ReportError(drives.status());
    auto r = report::WriteHtmlReport(args->analysis, *drives, args->out, args->options);
    if (!r) return ReportError(r.status());
    if (!args->quiet) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      fmt::print("wrote {} ({:.1f} KiB, {} cases, {} figures, {:.2f} s); figures as SVG in {}\n",
                 args->out, static_cast<double>(r->bytes) / 1024.0, r->cases, r->figures, s,
                 r->figures_dir);
    }
    return 0;
  });
}

}  // namespace heed::cli
