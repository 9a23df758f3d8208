// head.csv: the whole-file reader and the streaming reader in one part and in three parts on
// three threads (the split threshold lowered to 16 bytes, so that every input is split). The
// readers must agree: same success, same first error (in file order), same rows.
#include <atomic>

#include "fuzz/fuzz_util.h"
#include "heed/core/csv_parts.h"
#include "heed/io/drive_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace heed;
  csv_internal::min_part_bytes = 16;
  const std::string path = fuzz::WriteInput("head.csv", fuzz::AsText(data, size));
  auto whole = io::ReadHeadCsv(path);
  std::atomic<size_t> r1{0}, r3{0};
  auto one = io::StreamHeadCsv(path, 1, [&](size_t, const HeadSample&, uint32_t) { ++r1; });
  auto three = io::StreamHeadCsv(path, 3, [&](size_t, const HeadSample&, uint32_t) { ++r3; });
  fuzz::Check(whole.ok() == one.ok(), "ReadHeadCsv and StreamHeadCsv(1) disagree on success");
  fuzz::Check(one.ok() == three.ok(), "StreamHeadCsv(1) and (3) disagree on success");
  if (one.ok()) {
    fuzz::Check(whole->size() == r1 && r1 == r3, "the readers' rows differ");
  } else {
    fuzz::Check(one.status().message() == three.status().message(),
                "the first error differs by parts");
  }
  return 0;
}
