// A whole drive folder (head.csv, objects.csv on a second thread, ego.csv, drive.yaml), then the
// streaming analysis of it (pipeline::AnalyzeDriveFolder, all cores). The input holds the four
// files separated by lines "#--" (a missing section: an empty file; drive.yaml empty: absent).
#include <filesystem>

#include "fuzz/fuzz_util.h"
#include "heed/core/csv_parts.h"
#include "heed/io/drive_folder.h"
#include "heed/pipeline/analyze_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace heed;
  csv_internal::min_part_bytes = 16;  // every file read in parts on threads
  const auto s = fuzz::Sections(fuzz::AsText(data, size), "\n#--\n", 4);
  const char* names[] = {"drive/head.csv", "drive/objects.csv", "drive/ego.csv",
                         "drive/drive.yaml"};
  for (size_t k = 0; k < 4; ++k) {
    if (k == 3 && (s.size() < 4 || s[3].empty())) {
      std::filesystem::remove(fuzz::ScratchDir() + "/drive/drive.yaml");
      continue;
    }
    fuzz::WriteInput(names[k], k < s.size() ? s[k] : std::string_view());
  }
  const std::string folder = fuzz::ScratchDir() + "/drive";
  auto drive = io::ReadDriveFolder(folder);
  auto analysis = pipeline::AnalyzeDriveFolder(folder, {}, attention::AnalysisOptions{});
  // The streaming path checks less up front than the whole-folder reader (it never holds
  // objects.csv), but a folder the reader accepts must be analysable.
  if (drive.ok() && !analysis.ok()) {
    std::fprintf(stderr, "%s\n", analysis.status().message().c_str());
    fuzz::Check(false, "ReadDriveFolder accepts a folder AnalyzeDriveFolder rejects");
  }
  return 0;
}
