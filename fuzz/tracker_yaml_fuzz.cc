// The tracker's class parameters YAML (heed track --config).
#include "fuzz/fuzz_util.h"
#include "heed/tracking/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("tracker.yaml", heed::fuzz::AsText(data, size));
  (void)heed::tracking::LoadTrackerConfig(path);
  return 0;
}
