#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/report/html_report.h"

namespace heed::cli {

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
    auto r = report::WriteHtmlReport(args->analysis, args->drives, args->out, args->options);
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
