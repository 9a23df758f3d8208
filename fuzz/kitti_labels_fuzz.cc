// KITTI label_02/SEQ.txt.
#include "fuzz/fuzz_util.h"
#include "heed/io/kitti.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("labels.txt", heed::fuzz::AsText(data, size));
  auto labels = heed::io::ReadKittiLabels(path);
  if (labels.ok()) {
    for (const auto& o : *labels) (void)heed::io::KittiObjectClass(o.type);
  }
  return 0;
}
