#include "heed/core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace heed {

std::function<void(size_t, size_t)> StderrProgress(const std::string& command,
                                                   const std::string& what) {
  const bool tty = isatty(fileno(stderr)) != 0;
  return [command, what, tty, last = size_t{0}](size_t done, size_t total) mutable {
    const size_t step = std::max<size_t>(1, total / (tty ? 50 : 10));
    if (done == total || done >= last + step) {
      last = done;
      if (tty) {
        fmt::print(stderr, "\rheed {}: {} {}/{}{}", command, what, done, total,
                   done == total ? "\n" : "");
      } else {
        fmt::print(stderr, "heed {}: {} {}/{}\n", command, what, done, total);
      }
    }
  };
}

}  // namespace heed
