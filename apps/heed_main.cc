#include <cstdlib>

#include "heed/cli/cli.h"
#include "heed/core/memory.h"

int main(int argc, char** argv) {
  heed::HeapOptions heap;
  heap.huge_pages = std::getenv("HEED_NO_HUGE_PAGES") == nullptr;  // for comparisons
  heed::PrepareHeap(heap);
  return heed::cli::RunCli(argc, argv);
}
