#include "heed/recording/recording.h"

#include <filesystem>
#include <system_error>

namespace heed::recording {

int Recording::FindTopic(const std::string& name) const {
  const auto& t = topics();
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool IsRecordingPath(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(path);
  if (fs::is_regular_file(p, ec)) {
    const std::string ext = p.extension().string();
    return ext == ".bag" || ext == ".mcap";
  }
  if (!fs::is_directory(p, ec)) return false;
  if (fs::exists(p / "head.csv", ec)) return false;
  if (fs::exists(p / "metadata.yaml", ec)) return true;
  for (const auto& e : fs::directory_iterator(p, ec)) {
    if (e.path().extension() == ".mcap") return true;
  }
  return false;
}

}  // namespace heed::recording
