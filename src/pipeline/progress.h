// Internal to the pipeline: its progress and timing lines on stderr.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace heed::pipeline {

// "heed COMMAND: WHAT done/total": on a terminal one line that updates itself, in a log a line
// every 10 % (as the CLI's ProgressPrinter).
std::function<void(size_t, size_t)> StderrProgress(const std::string& command, const char* what);

}  // namespace heed::pipeline
