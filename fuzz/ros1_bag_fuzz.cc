// A ROS 1 bag: OpenRosBag, Read of every message, Decode of each with its topic's schema when
// the definition parses (fuzz/recording_fuzz_util.h).
#include "fuzz/recording_fuzz_util.h"
#include "heed/recording/bag.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("in.bag", heed::fuzz::AsText(data, size));
  heed::recording::BagReaderOptions options;
  options.max_record_bytes = 64u << 20;
  auto bag = heed::recording::OpenRosBag(path, options);
  if (bag.ok()) heed::fuzz::ReadAndDecodeAll(**bag);
  return 0;
}
