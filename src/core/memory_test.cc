#include "heed/core/memory.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

namespace heed {
namespace {

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
// The VmFlags line of the mapping of /proc/self/smaps that contains `addr`.
std::string VmFlagsOf(const void* addr) {
  std::ifstream in("/proc/self/smaps");
  std::string line;
  bool inside = false;
  const auto a = reinterpret_cast<uintptr_t>(addr);
  while (std::getline(in, line)) {
    uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (line.find('-') != std::string::npos && (head >> std::hex >> lo >> dash >> hi) &&
        dash == '-' && line.find(':') > line.find(' ')) {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return {};
}
#endif

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
TEST(MemoryTest, HeapBlocksComeFromTheHugePagePool) {
  const HeapSummary s = PrepareHeap();
  EXPECT_FALSE(s.tuned);  // the sanitizers' allocators are left alone, by design
  EXPECT_FALSE(s.huge_pages);
}
#else
// PrepareHeap acts once per process, so the checks run in a fresh one (gtest's "threadsafe"
// death-test style re-executes this test alone): an earlier test of the same binary that ran a
// command (a report: no huge pages) cannot decide what this one sees.
void CheckHeapInAFreshProcess() {
  const HeapSummary s = PrepareHeap();
  if (!s.tuned || !s.huge_pages) {
    std::fprintf(stderr, "glibc's heap did not grow by the pool (madvise or sbrk failed)\n");
    std::exit(1);
  }
  if (s.pool_bytes < (size_t{60} << 20)) {
    std::fprintf(stderr, "pool of %zu bytes\n", s.pool_bytes);
    std::exit(1);
  }
  // A large block (it would be mmapped by default) now lives in the marked stretch.
  std::unique_ptr<char, decltype(&std::free)> block(static_cast<char*>(std::malloc(4 << 20)),
                                                    &std::free);
  if (block == nullptr) std::exit(1);
  std::memset(block.get(), 1, 4 << 20);
  const std::string flags = VmFlagsOf(block.get() + (2 << 20));
  if (flags.find(" hg") == std::string::npos) {  // MADV_HUGEPAGE
    std::fprintf(stderr, "block not in a huge-page stretch: %s\n", flags.c_str());
    std::exit(1);
  }
  std::fprintf(stderr, "heap as expected\n");
  std::exit(0);
}

TEST(MemoryTest, HeapBlocksComeFromTheHugePagePool) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(CheckHeapInAFreshProcess(), testing::ExitedWithCode(0), "heap as expected");
}
#endif

}  // namespace
}  // namespace heed
