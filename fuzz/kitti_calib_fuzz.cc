// KITTI calib/SEQ.txt, and poses/SEQ.txt (the other matrix-per-line text format).
#include "fuzz/fuzz_util.h"
#include "heed/io/kitti.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("calib.txt", heed::fuzz::AsText(data, size));
  auto calib = heed::io::ReadKittiCalib(path);
  if (calib.ok()) (void)calib->Camera2();
  (void)heed::io::ReadKittiPoses(path);
  return 0;
}
