// The topic map YAML (--topics FILE).
#include "fuzz/fuzz_util.h"
#include "heed/ingest/topic_map.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("topics.yaml", heed::fuzz::AsText(data, size));
  auto map = heed::ingest::ReadTopicMap(path);
  if (!map.ok()) {
    heed::fuzz::Check(map.status().message().find(path) != std::string::npos,
                      "the error names the file");
  }
  return 0;
}
