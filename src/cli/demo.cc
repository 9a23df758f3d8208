#include <filesystem>
#include <fstream>
#include <map>
#include <memory>

#include <fmt/format.h>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/core/csv.h"
#include "heed/report/html_report.h"
#include "heed/sim/study.h"

namespace heed::cli {
namespace fs = std::filesystem;

void RegisterDemo(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string out = "heed-demo";
    uint64_t seed = 1;
    bool hard = false;
    std::string method = "paper";
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "demo",
      "Simulate the paper's study, analyse it with the paper's method and print the driver-by-lap\n"
      "table (the paper's Table II) and a summary per case.");
  sub->add_option("--out", args->out, "Folder for the simulated drives and the analysis")
      ->capture_default_str();
  sub->add_option("--seed", args->seed, "Random seed of the simulation")->capture_default_str();
  sub->add_option("--method", args->method, "paper (docs/method.md) or heed (attention evidence)")
      ->check(CLI::IsMember({"paper", "heed"}))
      ->capture_default_str();
  sub->add_flag("--hard", args->hard,
                "Simulate the hard low-attention behaviours (daydreaming forward, phone glances, "
                "one-side checks)");
  sub->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  ctx.runs.emplace_back(sub, [args]() {
    const std::string study_dir = (fs::path(args->out) / "study").string();
    const std::string analysis_dir = (fs::path(args->out) / "analysis").string();
    sim::StudyOptions so;
    so.seed = args->seed;
    so.hard = args->hard;
    const bool quiet = args->quiet;
    if (!quiet) fmt::print(stderr, "simulating the study into {}\n", study_dir);
    auto study = sim::WriteStudy(study_dir, so, [quiet](size_t d, size_t t) {
      if (!quiet && (d == t || d % 5 == 0)) fmt::print(stderr, "simulated {}/{} laps\n", d, t);
    });
    if (!study) return ReportError(study.status());
    AnalyzeRequest req;
    req.drive_dirs = study->drive_dirs;
    req.sites_path = study->sites_path;
    req.out_dir = analysis_dir;
    req.quiet = quiet;
    if (args->method == "heed") req.options.method = attention::Method::kHeed;
    auto r = RunAnalysis(req);
    if (!r) return ReportError(r.status());
    fmt::print("Attention per driver and lap (the paper's Table II):\n\n{}\n",
               report::FormatDriverTable(r->drivers));
    fmt::print("Cases:\n\n{}\n", FormatCaseSummary(*r));
    // Compare with the simulator's truth (the analysis itself never reads it).
    std::map<std::pair<std::string, int>, std::string> truth;
    auto tr = CsvReader::Open(study->truth_path);
    if (tr) {
      CsvReader& t = **tr;
      const int cd = t.Column("driver"), cl = t.Column("lap"), ca = t.Column("attention");
      while (cd >= 0 && cl >= 0 && ca >= 0 && t.Next()) {
        auto lap = t.Int(cl);
        if (lap) truth[{std::string(t.Field(cd)), static_cast<int>(*lap)}] = t.Field(ca);
      }
    }
    size_t agree = 0, total = 0;
    for (size_t d = 0; d < r->drivers.drivers.size(); ++d) {
      for (size_t l = 0; l < r->drivers.cells[d].size(); ++l) {
        const auto it = truth.find({r->drivers.drivers[d], static_cast<int>(l + 1)});
        if (it == truth.end()) continue;
        ++total;
        agree += r->drivers.cells[d][l] == it->second ? 1 : 0;
      }
    }
    fmt::print("Agreement with the simulator's truth: {}/{} laps ({:.0f} %)\n", agree, total,
               total ? 100.0 * agree / total : 0.0);
    const std::string html = (fs::path(args->out) / "report.html").string();
    auto rep = report::WriteHtmlReport(analysis_dir, {}, html, report::ReportOptions{});
    if (!rep) return ReportError(rep.status());
    fmt::print("\nFiles:\n  drives      {}/drive_*/\n  sites       {}\n  truth       {}\n"
               "  cases       {}/cases.csv\n  table       {}/drivers.csv\n  model       "
               "{}/model.json\n  report      {} (figures as SVG in {})\n",
               study_dir, study->sites_path, study->truth_path, analysis_dir, analysis_dir,
               analysis_dir, html, rep->figures_dir);
    return 0;
  });
}

}  // namespace heed::cli
