// objects.csv: the whole-file reader and the streaming reader in one part and in three parts on
// three threads (the split threshold lowered to 16 bytes, so that every input is split). The
// readers must agree: same success, same first error (in file order), same rows and
// unknown-class count.
#include <atomic>

#include "fuzz/fuzz_util.h"
#include "heed/core/csv_parts.h"
#include "heed/io/drive_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace heed;
  csv_internal::min_part_bytes = 16;
  const std::string path = fuzz::WriteInput("objects.csv", fuzz::AsText(data, size));
  size_t unknown = 0;
  auto whole = io::ReadObjectsCsv(path, &unknown);
  std::atomic<size_t> r1{0}, r3{0};
  auto one = io::StreamObjectsCsv(path, 1, [&](size_t, const Detection&, uint32_t) { ++r1; });
  auto three = io::StreamObjectsCsv(path, 3, [&](size_t, const Detection&, uint32_t) { ++r3; });
  fuzz::Check(whole.ok() == one.ok(), "ReadObjectsCsv and StreamObjectsCsv(1) disagree");
  fuzz::Check(one.ok() == three.ok(), "StreamObjectsCsv(1) and (3) disagree on success");
  if (one.ok()) {
    fuzz::Check(whole->size() == r1 && r1 == r3, "the readers' rows differ");
    fuzz::Check(unknown == one->unknown_rows && unknown == three->unknown_rows,
                "the readers' unknown-class rows differ");
  } else {
    fuzz::Check(one.status().message() == three.status().message(),
                "the first error differs by parts");
  }
  return 0;
}
