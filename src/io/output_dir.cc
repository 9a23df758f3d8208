#include "heed/io/output_dir.h"

#include <fcntl.h>  // renameat2
#include <fmt/format.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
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


namespace {
using FileId = std::pair<dev_t, ino_t>;

bool StatId(const char* path, bool follow, FileId* id, mode_t* mode = nullptr) {
  struct stat st {};
  if ((follow ? ::stat(path, &st) : ::lstat(path, &st)) != 0) return false;
  *id = {st.st_dev, st.st_ino};
  if (mode != nullptr) *mode = st.st_mode;
  return true;
}

constexpr size_t kMaxListed = 200000;  // entries looked at under one folder (a bound, not a limit)
constexpr size_t kBufferBytes = size_t{1} << 16;
}  // namespace

void InputFiles::Add(const std::string& path, bool with_files) {
  FileId id;
  mode_t mode = 0;
  if (path.empty() || path == "-" || !StatId(path.c_str(), true, &id, &mode)) return;
  if (ids_.insert(id).second) names_.push_back({id, path});
  if (!with_files || !S_ISDIR(mode)) return;
  std::error_code ec;
  size_t n = 0;
  for (auto it = fs::recursive_directory_iterator(path, ec);
       !ec && it != fs::recursive_directory_iterator() && ++n <= kMaxListed; it.increment(ec)) {
    if (StatId(it->path().c_str(), true, &id) && ids_.insert(id).second) {
      names_.push_back({id, it->path().string()});
    }
  }
}

void InputFiles::AddFiles(const std::string& dir, const std::vector<std::string>& names) {
  for (const auto& n : names) Add((fs::path(dir) / n).string());
}

std::string InputFiles::NameOf(FileId id) const {
  for (const auto& [i, name] : names_) {
    if (i == id) return name;
  }
  return {};
}

Status InputFiles::CheckOutput(const std::string& output, const std::string& option) const {
  FileId id;
  if (output.empty() || output == "-" || !StatId(output.c_str(), true, &id) ||
      ids_.count(id) == 0) {
    return Status::Ok();
  }
  return InvalidInput(fmt::format("{}{}: is the input {}: heed writes no output over its "
                                  "inputs (choose another path)",
                                  option.empty() ? "" : option + " ", output, NameOf(id)));
}

std::string InputFiles::Find(const std::string& path) const {
  FileId id;
  mode_t mode = 0;
  // Not followed: replacing a symlink leaves its target alone.
  if (ids_.empty() || !StatId(path.c_str(), false, &id, &mode)) return {};
  if (ids_.count(id) != 0) return NameOf(id);
  if (!S_ISDIR(mode)) return {};
  std::error_code ec;
  size_t n = 0;
  for (auto it = fs::recursive_directory_iterator(path, ec);
       !ec && it != fs::recursive_directory_iterator() && ++n <= kMaxListed; it.increment(ec)) {
    if (StatId(it->path().c_str(), false, &id) && ids_.count(id) != 0) return NameOf(id);
  }
  return {};
}

StagedDir::StagedDir(std::string dir, std::set<std::string> replaces)
    : replaces_(std::move(replaces)) {
  fs::path d = fs::path(std::move(dir)).lexically_normal();
  if (d.has_filename() == false) d = d.parent_path();  // "out/" -> "out"
  if (d.empty() || d == "." || d == "..") d = fs::absolute(d).lexically_normal();
  std::error_code ec;
  if (fs::is_symlink(d, ec)) {
    // Written where the symlink points (the symlink stays); a dangling one is refused by
    // Commit().
    const fs::path target = fs::canonical(d, ec);
    if (!ec) {
      symlink_target_ = target.string();
      d = target;
    }
  }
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

// Each new entry swapped with its previous version (or renamed in when there is none), each in
// one step; on the first that fails, those done are undone in reverse order.
Status StagedDir::MoveInOneByOne() {
  enum class Kind { kNew, kSwapped, kAside };
  std::vector<std::pair<std::string, Kind>> done;
  const fs::path staging(staging_), dir(dir_);
  Status failure;
  for (const std::string& n : top_names_) {
    const fs::path from = staging / n, to = dir / n;
    struct stat st {};
    if (::lstat(to.c_str(), &st) != 0) {
      if (renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0 ||
          (errno == EINVAL && ::rename(from.c_str(), to.c_str()) == 0)) {
        done.emplace_back(n, Kind::kNew);
        continue;
      }
      failure = IoError(fmt::format("{}: cannot move {} into place ({}); the folder is left as "
                                    "it was",
                                    dir_, n, std::strerror(errno)));
      break;
    }
    if (renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_EXCHANGE) == 0) {
      done.emplace_back(n, Kind::kSwapped);
      continue;
    }
    if (errno == EINVAL || errno == ENOSYS) {
      // No exchange on this filesystem: the previous entry aside into the staging folder,
      // then the new one in.
      const fs::path aside = staging / (".prev-" + n);
      if (::rename(to.c_str(), aside.c_str()) == 0) {
        if (::rename(from.c_str(), to.c_str()) == 0) {
          done.emplace_back(n, Kind::kAside);
          continue;
        }
        const int e = errno;
        (void)::rename(aside.c_str(), to.c_str());
        errno = e;
      }
    }
    failure = IoError(fmt::format("{}: cannot replace {} ({}); the folder is left as it was",
                                  dir_, n, std::strerror(errno)));
    break;
  }
  if (failure.ok()) return failure;
  for (auto it = done.rbegin(); it != done.rend(); ++it) {
    const fs::path from = staging / it->first, to = dir / it->first;
    switch (it->second) {
      case Kind::kNew:
        (void)::rename(to.c_str(), from.c_str());
        break;
      case Kind::kSwapped:
        (void)renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_EXCHANGE);
        break;
      case Kind::kAside:
        (void)::rename(to.c_str(), from.c_str());
        (void)::rename((staging / (".prev-" + it->first)).c_str(), to.c_str());
        break;
    }
  }
  return failure;
}

Status StagedDir::CheckInputs() const {
  if (inputs_.empty()) return Status::Ok();
  std::error_code ec;
  std::vector<std::string> replaced;
  if (!fs::is_directory(dir_, ec)) {
    replaced.push_back(dir_);
  } else {
    for (const std::set<std::string>* names : {&top_names_, &replaces_}) {
      for (const std::string& n : *names) replaced.push_back((fs::path(dir_) / n).string());
    }
  }
  for (const std::string& r : replaced) {
    if (const std::string in = inputs_.Find(r); !in.empty()) {
      return InvalidInput(fmt::format("{}: {} {}: heed writes no output over its inputs (choose "
                                      "another folder)",
                                      dir_, r == dir_ ? "is the input" : "would replace the input",
                                      in));
    }
  }
  return Status::Ok();
}

Status StagedDir::Commit() {
  std::error_code ec;
  const fs::path dir(dir_);
  if (const fs::path parent = dir.parent_path(); !parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec)
      return IoError(fmt::format("{}: cannot create folder ({})", parent.string(), ec.message()));
  }
  if (fs::is_symlink(dir, ec)) {
    return InvalidInput(fmt::format("{}: is a symlink to nothing (give the folder itself)", dir_));
  }
  // Holds `dir` anything this folder does not write (other than stale temporaries)?
  bool only_ours = true;
  const bool exists = fs::exists(dir, ec);
  if (exists && !fs::is_directory(dir, ec)) {
    HEED_RETURN_IF_ERROR(CheckInputs());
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
  // No input among what is replaced (swapped as a whole, the previous folder holds only these
  // names and stale temporaries).
  HEED_RETURN_IF_ERROR(CheckInputs());
  if (!exists) {
    fs::rename(staging_, dir, ec);
    if (ec) return IoError(fmt::format("{}: cannot move into place ({})", dir_, ec.message()));
  } else if (only_ours &&
             renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dir_.c_str(), RENAME_EXCHANGE) == 0) {
    // Swapped: the staging name now holds the previous folder, removed below.
  } else {
    // Other files beside ours (or no exchange here): ours swapped in one by one, all or none.
    HEED_RETURN_IF_ERROR(MoveInOneByOne());
  }
  committed_ = true;
  std::error_code ignore;
  fs::remove_all(staging_, ignore);  // empty, or the previous folder's entries
  RemoveStaleTemporaries(dir);
  return Status::Ok();
}

Result<std::unique_ptr<OutputStream>> OutputStream::Open(const std::string& path,
                                                         bool dash_is_stdout) {
  std::unique_ptr<OutputStream> o(new OutputStream());
  o->path_ = path;
  o->buffer_.reserve(kBufferBytes);
  if (path.empty()) return InvalidInput("an output path is empty");
  if (dash_is_stdout && path == "-") {
    o->fd_ = STDOUT_FILENO;  // not closed
    return o;
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    // Not a regular file (or a symlink to one): written in place, never replaced.
    if (S_ISDIR(st.st_mode)) return IoError(fmt::format("{}: is a folder, not a file", path));
    if (S_ISBLK(st.st_mode)) {
      return InvalidInput(fmt::format("{}: is a block device: heed writes no output onto a disk",
                                      path));
    }
    if (S_ISSOCK(st.st_mode)) {
      sockaddr_un addr{};
      addr.sun_family = AF_UNIX;
      if (path.size() >= sizeof(addr.sun_path)) {
        return IoError(fmt::format("{}: socket path too long to connect to", path));
      }
      std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
      o->fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
      if (o->fd_ >= 0 && ::connect(o->fd_, reinterpret_cast<const sockaddr*>(&addr),
                                   sizeof(addr)) != 0) {
        const int e = errno;
        ::close(o->fd_);
        o->fd_ = -1;
        errno = e;
      }
    } else {
      o->fd_ = ::open(path.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);  // FIFO: waits for a reader
    }
    if (o->fd_ < 0) return IoError(fmt::format("{}: cannot open ({})", path, std::strerror(errno)));
    o->own_fd_ = true;
    return o;
  }
  // A regular file or none yet: a temporary beside the target (a symlink's target: the symlink
  // stays), renamed over it by Commit().
  fs::path target(path);
  std::error_code ec;
  if (fs::is_symlink(target, ec)) {
    const fs::path resolved = fs::weakly_canonical(target, ec);
    if (!ec) target = resolved;
  }
  o->target_ = target.string();
  const fs::path tmp = target.parent_path() / TempName(target);
  o->fd_ = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (o->fd_ < 0) {
    const std::string why = std::strerror(errno);
    const fs::path dir = target.parent_path().empty() ? "." : target.parent_path();
    return IoError(fs::is_directory(dir, ec)
                       ? fmt::format("{}: cannot create ({})", path, why)
                       : fmt::format("{}: folder {} does not exist", path, dir.string()));
  }
  o->own_fd_ = true;
  o->tmp_ = tmp.string();
  return o;
}

OutputStream::~OutputStream() {
  if (own_fd_ && fd_ >= 0) ::close(fd_);
  if (!committed_ && !tmp_.empty()) ::unlink(tmp_.c_str());
}

Status OutputStream::WriteAll(const char* data, size_t size) {
  size_t off = 0;
  while (error_.ok() && off < size) {
    const ssize_t n = ::write(fd_, data + off, size - off);
    const int e = errno;
    if (n > 0) {
      off += static_cast<size_t>(n);
    } else if (n < 0 && e == EINTR) {
      continue;
    } else if (n < 0 && e == EAGAIN) {
      ::usleep(1000);  // a non-blocking descriptor we were handed (standard output)
    } else if (n < 0 && e == EPIPE) {
      error_ = OutputClosed(fmt::format("{}: closed by its reader", path_));
    } else {
      error_ = IoError(fmt::format("{}: write failed ({})", path_, std::strerror(e)));
    }
  }
  return error_;
}

Status OutputStream::Flush() {
  const Status st = WriteAll(buffer_.data(), buffer_.size());
  buffer_.clear();
  return st;
}

Status OutputStream::Write(std::string_view data) {
  if (!error_.ok()) return error_;
  if (buffer_.size() + data.size() < kBufferBytes) {
    buffer_.append(data);
    return Status::Ok();
  }
  HEED_RETURN_IF_ERROR(Flush());
  return WriteAll(data.data(), data.size());
}

Status OutputStream::Commit() {
  HEED_RETURN_IF_ERROR(Flush());
  if (own_fd_) {
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0 && errno != EINTR) {
      return IoError(fmt::format("{}: write failed ({})", path_, std::strerror(errno)));
    }
  }
  if (!tmp_.empty()) {
    if (::rename(tmp_.c_str(), target_.c_str()) != 0) {
      return IoError(
          fmt::format("{}: cannot rename into place ({})", path_, std::strerror(errno)));
    }
    committed_ = true;
    RemoveStaleTemporaries(target_);
  }
  committed_ = true;
  return Status::Ok();
}

namespace {
Status WriteWhole(const std::string& path, std::string_view content, bool dash_is_stdout) {
  auto out = OutputStream::Open(path, dash_is_stdout);
  if (!out) return out.status();
  HEED_RETURN_IF_ERROR((*out)->Write(content));
  return (*out)->Commit();
}
}  // namespace

Status WriteOutput(const std::string& path, std::string_view content) {
  return WriteWhole(path, content, true);
}

Status WriteFileAtomically(const std::string& path, std::string_view content) {
  return WriteWhole(path, content, false);
}

}  // namespace heed::io
