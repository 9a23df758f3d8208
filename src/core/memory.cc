#include "heed/core/memory.h"

#include <cstdint>
#include <cstdlib>

#if defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace heed {
namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

// The gap below the first huge-page boundary, kept allocated (and untouched) for the process's
// life so that later blocks start inside the marked stretch. Reachable, so not a leak.
void* g_filler = nullptr;

HeapSummary PrepareHeapOnce(const HeapOptions& options) {
  HeapSummary s;
#if defined(__GLIBC__)
  if (kSanitized) return s;
  // Large blocks from the heap (not mmap), kept there when freed; one arena for all threads.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_ARENA_MAX, 1);
  s.tuned = true;
  if (!options.huge_pages || options.huge_page_pool_mib == 0) return s;
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  const size_t pool = options.huge_page_pool_mib << 20;
  // A small block grows the heap by the pad. malloc then writes the header of the new top just
  // after the block: the marking starts at the first 2 MiB boundary past that header, because a
  // range touched before it is marked stays in 4 KiB pages.
  mallopt(M_TOP_PAD, static_cast<int>(pool));
  const auto brk0 = reinterpret_cast<uintptr_t>(sbrk(0));
  constexpr size_t kProbe = 1 << 20;
  void* probe = std::malloc(kProbe);
  const auto brk1 = reinterpret_cast<uintptr_t>(sbrk(0));
  const auto p = reinterpret_cast<uintptr_t>(probe);
  mallopt(M_TOP_PAD, 128 << 10);  // back to glibc's default growth step
  // Only when the block came from the top of the main heap (it may start in the old top, below
  // brk0) and the heap grew by the pad.
  if (probe == nullptr || p >= brk1 || brk1 - p < pool || brk1 - brk0 < pool / 2) {
    std::free(probe);
    return s;
  }
  const uintptr_t start = (p + kProbe + 4096 + kHuge - 1) & ~(kHuge - 1);
  if (start + kHuge > brk1 ||
      madvise(reinterpret_cast<void*>(start), brk1 - start, MADV_HUGEPAGE) != 0) {
    std::free(probe);
    return s;
  }
  // The probe becomes the filler: grown in place into the top of the heap to end just below the
  // boundary (the top's header is then written below it too), and kept, so that later blocks
  // start inside the marked stretch.
  void* filler = std::realloc(probe, start - p - 64);
  if (filler != probe) {  // moved: the layout is not what we expect; leave the marking
    std::free(filler);
    return s;
  }
  g_filler = filler;
  s.huge_pages = true;
  s.pool_bytes = brk1 - start;
#else
  (void)options;
#endif
  return s;
}

}  // namespace

HeapSummary PrepareHeap(const HeapOptions& options) {
  static const HeapSummary first = PrepareHeapOnce(options);  // once per process
  return first;
}

}  // namespace heed
