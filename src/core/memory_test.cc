#include "heed/core/memory.h"

#include <gtest/gtest.h>

#include <cstdint>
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

TEST(MemoryTest, HeapBlocksComeFromTheHugePagePool) {
  const HeapSummary s = PrepareHeap();
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  EXPECT_FALSE(s.tuned);  // the sanitizers' allocators are left alone, by design
  EXPECT_FALSE(s.huge_pages);
#else
  ASSERT_TRUE(s.tuned);
  ASSERT_TRUE(s.huge_pages) << "glibc's heap did not grow by the pool (madvise or sbrk failed)";
  EXPECT_GE(s.pool_bytes, size_t{60} << 20);
  // A large block (it would be mmapped by default) now lives in the marked stretch.
  std::unique_ptr<char, decltype(&std::free)> block(static_cast<char*>(std::malloc(4 << 20)),
                                                    &std::free);
  ASSERT_NE(block, nullptr);
  std::memset(block.get(), 1, 4 << 20);
  const std::string flags = VmFlagsOf(block.get() + (2 << 20));
  EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;  // MADV_HUGEPAGE
#endif
}

}  // namespace
}  // namespace heed
