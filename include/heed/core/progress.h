// Progress lines on stderr, shared by the CLI and the pipeline.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace heed {

// "heed COMMAND: WHAT done/total": on a terminal one line that updates itself, in a log a line
// every 10 %.
std::function<void(size_t, size_t)> StderrProgress(const std::string& command,
                                                   const std::string& what);

}  // namespace heed
