// Registration of the subcommands on the CLI11 app (internal to the CLI).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <initializer_list>
#include <string_view>
#include <utility>
#include <vector>

#include "heed/core/status.h"

namespace heed::cli {

struct CommandContext {
  std::vector<std::pair<CLI::App*, std::function<int()>>> runs;
};

void RegisterAnalyze(CLI::App& app, CommandContext& ctx);
void RegisterSimulate(CLI::App& app, CommandContext& ctx);
void RegisterDemo(CLI::App& app, CommandContext& ctx);
void RegisterReport(CLI::App& app, CommandContext& ctx);
void RegisterEval(CLI::App& app, CommandContext& ctx);
void RegisterTrack(CLI::App& app, CommandContext& ctx);
void RegisterLocalise(CLI::App& app, CommandContext& ctx);
void RegisterInspect(CLI::App& app, CommandContext& ctx);  // recording.cc
void RegisterIngest(CLI::App& app, CommandContext& ctx);
void RegisterHeadpose(CLI::App& app, CommandContext& ctx);
void RegisterDetect(CLI::App& app, CommandContext& ctx);  // vision plugin
void RegisterMonitor(CLI::App& app, CommandContext& ctx);

// Prints "heed: error: MESSAGE" on stderr and returns the exit code.
int ReportError(const Status& s);
// A command-line mistake (CLI11 parse error): "heed: error: WHAT (see heed --help)" on one line,
// exit code 2 (bad input).
int CommandLineError(const std::string& what);

// Where a command's summary goes: stderr when one of its outputs is "-" (standard output
// carries the data), else stdout.
std::FILE* SummaryStream(std::initializer_list<std::string_view> outputs);

// Progress of `command` on stderr, "heed COMMAND: WHAT done/total": on a terminal one line that
// updates itself, in a log a line every 10 %. Null when quiet.
std::function<void(size_t, size_t)> ProgressPrinter(bool quiet, const char* command,
                                                    const char* what);

}  // namespace heed::cli
