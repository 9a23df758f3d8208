// drive.yaml (yaml-cpp underneath: deep nesting must be an error, not a stack overflow).
#include "fuzz/fuzz_util.h"
#include "heed/io/drive_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = heed::fuzz::WriteInput("drive.yaml", heed::fuzz::AsText(data, size));
  (void)heed::io::ReadDriveYaml(path, "fuzz");
  return 0;
}
