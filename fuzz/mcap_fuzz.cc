// An MCAP file: OpenMcap, Read of every message, Decode of each with its channel's schema when
// the definition parses (fuzz/recording_fuzz_util.h). CRCs are not checked, so the fuzzer
// reaches the records behind them.
#include "fuzz/recording_fuzz_util.h"
#include "heed/recording/mcap.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("in.mcap", heed::fuzz::AsText(data, size));
  heed::recording::McapReaderOptions options;
  options.max_record_bytes = 64u << 20;
  options.check_crc = (size > 0 && data[size - 1] % 2 == 0);
  auto mcap = heed::recording::OpenMcap(path, options);
  if (mcap.ok()) heed::fuzz::ReadAndDecodeAll(**mcap);
  return 0;
}
