// The head-pose face model JSON (heed headpose --face-model).
#include "fuzz/fuzz_util.h"
#include "heed/headpose/pose.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("face_model.json",
                                                  heed::fuzz::AsText(data, size));
  (void)heed::headpose::LoadFaceModel(path);
  return 0;
}
