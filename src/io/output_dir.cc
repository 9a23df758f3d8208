#include "heed/io/output_dir.h"

#include <fcntl.h>  // renameat2
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace heed::io {
namespace fs = std::filesystem;

namespace {
// Removes the temporaries `.NAME.tmp-PID` beside `final_path` that a run killed before its
// rename left behind (their PID is no longer running), so that they do not pile up; staging
// folders of io::StagedDir (same names) with what they hold.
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
    if (pid > 0 && pid != ::getpid() && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code ignore;
      fs::remove_all(e.path(), ignore);
    }
  }
}

std::string TempName(const fs::path& final_path) {
  return fmt::format(".{}.tmp-{}", final_path.filename().string(), ::getpid());
}

Status WriteNewFile(const fs::path& path, const std::string& content, const std::string& shown) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << content;
  out.close();
  if (!out) {
    return IoError(fmt::format("{}: write failed ({}; disk full?)", shown, std::strerror(errno)));
  }
  return Status::Ok();
}
}  // namespace

StagedDir::StagedDir(std::string dir, std::set<std::string> replaces)
    : replaces_(std::move(replaces)) {
  fs::path d = fs::path(std::move(dir)).lexically_normal();
  if (d.has_filename() == false) d = d.parent_path();  // "out/" -> "out"
  if (d.empty() || d == "." || d == "..") d = fs::absolute(d).lexically_normal();
  dir_ = d.string();
  const fs::path parent = d.parent_path().empty() ? fs::path(".") : d.parent_path();
  staging_ = (parent / TempName(d)).string();
}

StagedDir::~StagedDir() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

Status StagedDir::Add(const std::string& name, const std::string& content) {
  const fs::path path = fs::path(staging_) / name;
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec) {
    return IoError(
        fmt::format("{}: cannot create folder ({})", path.parent_path().string(), ec.message()));
  }
  top_names_.insert(fs::path(name).begin()->string());
  return WriteNewFile(path, content, (fs::path(dir_) / name).string());
}

Status StagedDir::Commit() {
  std::error_code ec;
  const fs::path dir(dir_);
  if (const fs::path parent = dir.parent_path(); !parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec)
      return IoError(fmt::format("{}: cannot create folder ({})", parent.string(), ec.message()));
  }
  // Holds `dir` anything this folder does not write (other than stale temporaries)?
  bool only_ours = true;
  const bool exists = fs::exists(dir, ec);
  if (exists && !fs::is_directory(dir, ec)) {
    return IoError(fmt::format("{}: exists and is not a folder", dir_));
  }
  if (exists) {
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string n = e.path().filename().string();
      if (top_names_.count(n) == 0 && replaces_.count(n) == 0 && n.find(".tmp-") == std::string::npos) {
        only_ours = false;
      }
    }
    if (ec) return IoError(fmt::format("{}: cannot list ({})", dir_, ec.message()));
  }
  if (!exists) {
    fs::rename(staging_, dir, ec);
  } else if (only_ours &&
             renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dir_.c_str(), RENAME_EXCHANGE) == 0) {
    // Swapped: the staging name now holds the previous folder, removed below.
  } else {
    // Other files beside ours (or no exchange on this filesystem): ours moved in one by one,
    // each in one step — a file renamed over its previous version, a folder swapped with its
    // previous version (which then goes with the staging folder).
    for (const std::string& n : top_names_) {
      const fs::path from = fs::path(staging_) / n, to = dir / n;
      if (fs::is_directory(to, ec) && renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(),
                                                RENAME_EXCHANGE) == 0) {
        continue;
      }
      if (fs::is_directory(to, ec)) fs::remove_all(to, ec);  // no exchange here: best effort
      fs::rename(from, to, ec);
      if (ec) break;
    }
  }
  if (ec) return IoError(fmt::format("{}: cannot move into place ({})", dir_, ec.message()));
  committed_ = true;
  std::error_code ignore;
  fs::remove_all(staging_, ignore);  // empty, or the previous folder after the exchange
  RemoveStaleTemporaries(dir);
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path, const std::string& content) {
  const fs::path final_path(path);
  const fs::path tmp = final_path.parent_path() / TempName(final_path);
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
