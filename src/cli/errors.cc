// The CLI's mapping of errors to messages and exit codes, and its progress lines (shared with the
// vision plugin).
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "heed/core/progress.h"
#include "heed/cli/cli.h"
#include "heed/cli/commands.h"

namespace heed::cli {

int ExitCode(const Status& s) {
  // A reader that closed its pipe early (`| head -1`) stopped heed: that is no failure.
  if (s.code() == ErrorCode::kOutputClosed) return 0;
  return static_cast<int>(s.code());
}

int ReportError(const Status& s) {
  if (s.code() != ErrorCode::kOutputClosed) fmt::print(stderr, "heed: error: {}\n", s.message());
  return ExitCode(s);
}

std::FILE* SummaryStream(std::initializer_list<std::string_view> outputs) {
  for (const std::string_view o : outputs) {
    if (o == "-") return stderr;
  }
  return stdout;
}

int CommandLineError(const std::string& what) {
  std::string line = what;
  std::replace(line.begin(), line.end(), '\n', ' ');
  fmt::print(stderr, "heed: error: {} (see heed --help)\n", line);
  return static_cast<int>(ErrorCode::kInvalidInput);
}

std::function<void(size_t, size_t)> ProgressPrinter(bool quiet, const char* command,
                                                    const char* what) {
  if (quiet) return nullptr;
  return StderrProgress(command, what);
}

}  // namespace heed::cli
