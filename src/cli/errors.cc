// The CLI's mapping of errors to messages and exit codes (shared with the vision plugin).
#include <fmt/format.h>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"

namespace heed::cli {

int ExitCode(const Status& s) { return static_cast<int>(s.code()); }

int ReportError(const Status& s) {
  fmt::print(stderr, "heed: error: {}\n", s.message());
  return ExitCode(s);
}

}  // namespace heed::cli
