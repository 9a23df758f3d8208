// BOXES.csv, the 2D detections of heed localise (with and without a score threshold).
#include "fuzz/fuzz_util.h"
#include "heed/io/boxes.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("BOXES.csv", heed::fuzz::AsText(data, size));
  (void)heed::io::ReadBoxesCsv(path);
  (void)heed::io::ReadBoxesCsv(path, 0.5);
  return 0;
}
