#include "heed/cli/cli.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "heed/cli/commands.h"

namespace heed::cli {

int RunCli(int argc, char** argv) {
  CLI::App app{
      "heed: is the safety driver paying attention to the road users around the car?\n"
      "Fuses the driver's head pose with the vehicle's perception (METHOD.md)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "heed 0.1.0");
  CommandContext ctx;
  RegisterAnalyze(app, ctx);
  RegisterSimulate(app, ctx);
  RegisterDemo(app, ctx);
  RegisterReport(app, ctx);
  RegisterEval(app, ctx);
  RegisterTrack(app, ctx);
  RegisterHeadpose(app, ctx);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  for (const auto& run : ctx.runs) {
    if (run.first->parsed() && run.first->get_subcommands().empty()) return run.second();
  }
  return 1;
}

int ReportError(const Status& s) {
  fmt::print(stderr, "heed: error: {}\n", s.message());
  return ExitCode(s);
}

}  // namespace heed::cli
