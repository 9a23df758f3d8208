// A KITTI velodyne scan (float32 x, y, z, reflectance per point).
#include "fuzz/fuzz_util.h"
#include "heed/io/kitti.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("scan.bin", heed::fuzz::AsText(data, size));
  auto points = heed::io::ReadKittiVelodyne(path);
  if (points.ok() && size % 16 == 0) {
    heed::fuzz::Check(points->size() <= size / 16, "more points than the file holds");
  }
  return 0;
}
