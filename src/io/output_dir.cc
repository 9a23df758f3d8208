#include "heed/io/output_dir.h"

#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <fmt/format.h>

namespace heed::io {
namespace fs = std::filesystem;

namespace {
// Removes the temporaries `.NAME.tmp-PID` beside `final_path` that a run killed before its
// rename left behind (their PID is no longer running), so that they do not pile up.
void RemoveStaleTemporaries(const fs::path& final_path) {
  const fs::path dir = final_path.parent_path().empty() ? "." : final_path.parent_path();
  const std::string prefix = "." + final_path.filename().string() + ".tmp-";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string pid_text = name.substr(prefix.size());
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    const long pid = std::strtol(pid_text.c_str(), nullptr, 10);
    if (pid > 0 && pid != ::getpid() && ::kill(static_cast<pid_t>(pid), 0) != 0 &&
        errno == ESRCH) {
      std::error_code ignore;
      fs::remove(e.path(), ignore);
    }
  }
}
}  // namespace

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
  if (!out) {
    return IoError(fmt::format("{}: write failed ({}; disk full?)", final_path.string(),
                               std::strerror(errno)));
  }
  return Status::Ok();
}

Status OutputDir::Commit() {
  std::error_code ec;
  for (const auto& [tmp, final_path] : pending_) {
    fs::rename(tmp, final_path, ec);
    if (ec) return IoError(fmt::format("{}: cannot rename into place ({})", final_path, ec.message()));
  }
  committed_ = true;
  for (const auto& [tmp, final_path] : pending_) RemoveStaleTemporaries(final_path);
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
  RemoveStaleTemporaries(final_path);
  return Status::Ok();
}

}  // namespace heed::io
