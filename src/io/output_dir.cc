#include "heed/io/output_dir.h"

#include <unistd.h>

#include <filesystem>
#include <cerrno>
#include <cstring>
#include <fstream>

#include <fmt/format.h>

namespace heed::io {
namespace fs = std::filesystem;

OutputDir::~OutputDir() {
  if (committed_) return;
  std::error_code ec;
  for (const auto& [tmp, final_path] : pending_) fs::remove(tmp, ec);
}

Status OutputDir::Add(const std::string& name, const std::string& content) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) return IoError(fmt::format("{}: cannot create folder ({})", dir_, ec.message()));
  const fs::path final_path = fs::path(dir_) / name;
  const fs::path tmp = fs::path(dir_) / fmt::format(".{}.tmp-{}", name, ::getpid());
  pending_.emplace_back(tmp.string(), final_path.string());
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  out << content;
  out.close();
  if (!out) return IoError(fmt::format("{}: write failed", final_path.string()));
  return Status::Ok();
}

Status OutputDir::Commit() {
  std::error_code ec;
  for (const auto& [tmp, final_path] : pending_) {
    fs::rename(tmp, final_path, ec);
    if (ec) return IoError(fmt::format("{}: cannot rename into place ({})", final_path, ec.message()));
  }
  committed_ = true;
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path, const std::string& content) {
  const fs::path final_path(path);
  const fs::path tmp = final_path.parent_path() /
                       fmt::format(".{}.tmp-{}", final_path.filename().string(), ::getpid());
  std::error_code ec;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      const std::string why = std::strerror(errno);
      const fs::path dir = final_path.parent_path().empty() ? "." : final_path.parent_path();
      return IoError(fs::is_directory(dir, ec)
                         ? fmt::format("{}: cannot create ({})", path, why)
                         : fmt::format("{}: folder {} does not exist", path, dir.string()));
    }
    out << content;
    out.close();
    if (!out) {
      fs::remove(tmp, ec);
      return IoError(fmt::format("{}: write failed (disk full?)", path));
    }
  }
  fs::rename(tmp, final_path, ec);
  if (ec) {
    std::error_code ignore;
    fs::remove(tmp, ignore);
    return IoError(fmt::format("{}: cannot rename into place ({})", path, ec.message()));
  }
  return Status::Ok();
}

}  // namespace heed::io
