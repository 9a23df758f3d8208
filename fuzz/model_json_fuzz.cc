// model.json, the saved cascade (in-memory entry point).
#include "fuzz/fuzz_util.h"
#include "heed/io/model_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)heed::io::ModelFromJson(std::string(heed::fuzz::AsText(data, size)), "model.json");
  return 0;
}
