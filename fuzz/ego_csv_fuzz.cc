// ego.csv (whole-file reader, in parts on threads: split threshold lowered to 16 bytes).
#include "fuzz/fuzz_util.h"
#include "heed/core/csv_parts.h"
#include "heed/io/drive_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  heed::csv_internal::min_part_bytes = 16;
  (void)heed::io::ReadEgoCsv(heed::fuzz::WriteInput("ego.csv", heed::fuzz::AsText(data, size)));
  return 0;
}
