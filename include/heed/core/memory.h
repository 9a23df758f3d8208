// Process-wide heap settings for commands that stream large files (heed analyze, demo, report).
//
// On the virtual machines heed is measured on, a page fault costs 2-10 us, and a 1-hour drive
// touches ~6 MiB of fresh heap (ego poses, head samples, conditioned series): ~1 500 faults,
// about a fifth of `heed analyze`'s time. PrepareHeap keeps freed blocks in the heap for reuse
// (no mmap/munmap per large vector, one arena for all threads) and marks a reserved stretch
// of the heap for transparent huge pages (madvise), so fresh memory arrives 2 MiB per fault.
// Nothing changes in what the program computes. See docs/benchmarks.md for the measurement.
#pragma once

#include <cstddef>
#include <utility>

namespace heed {

struct HeapOptions {
  // Heap reserved (virtual; touched only as used) and marked for huge pages.
  size_t huge_page_pool_mib = 64;
  bool huge_pages = true;
};

struct HeapSummary {
  bool tuned = false;       // malloc options applied (glibc)
  bool huge_pages = false;  // the pool is marked MADV_HUGEPAGE
  size_t pool_bytes = 0;
};

// Call at the start of a command, before threads start; later calls return the first call's
// summary. A no-op under AddressSanitizer (it has its own allocator) and wherever the heap
// does not behave as glibc's main arena does.
HeapSummary PrepareHeap(const HeapOptions& options = {});

// A value alone on its cache lines: for per-thread state kept side by side in an array (vectors
// of per-part accumulators), which would otherwise share lines between threads (false sharing).
template <typename T>
struct alignas(64) CacheLinePadded {
  template <typename... Args>
  explicit CacheLinePadded(Args&&... args) : value(std::forward<Args>(args)...) {}
  CacheLinePadded() = default;
  T value;
};

}  // namespace heed
