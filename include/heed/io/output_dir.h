// Outputs: a whole folder written all or nothing (StagedDir), one file or stream (OutputStream,
// WriteFileAtomically, WriteOutput), and the inputs that no output may overwrite (InputFiles).
#pragma once

#include <sys/types.h>

#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "heed/core/status.h"

namespace heed::io {

// The files a command reads, so that no output is written over one of them. Compared by
// device and inode: another spelling of the path, a symlink or a hard link is caught too.
class InputFiles {
 public:
  // A file, or a folder (itself, and with `with_files` every file under it, e.g. a rosbag2
  // folder). A path that does not exist is ignored (its reader reports it).
  void Add(const std::string& path, bool with_files = false);
  // The named files of a folder that exist (a drive folder's head.csv, objects.csv, ...).
  void AddFiles(const std::string& dir, const std::vector<std::string>& names);
  // Bad input (exit 2) when `output` is, or resolves to, one of the inputs; "-" never is.
  Status CheckOutput(const std::string& output, const std::string& option = "") const;
  // The input that `path` (a file or, recursively, a folder that an output would replace)
  // is or holds; empty when none.
  std::string Find(const std::string& path) const;
  bool empty() const { return ids_.empty(); }

 private:
  std::set<std::pair<dev_t, ino_t>> ids_;
  std::vector<std::pair<std::pair<dev_t, ino_t>, std::string>> names_;  // id -> path as given
  std::string NameOf(std::pair<dev_t, ino_t> id) const;
};

// A whole folder written all or nothing: the files go into a hidden sibling `.NAME.tmp-PID/`
// and Commit() moves the folder into place in one step — renamed when `dir` does not exist,
// swapped with the previous one (renameat2 RENAME_EXCHANGE) and the previous one removed when
// `dir` holds nothing but names this folder writes or `replaces` (files an earlier run of the
// same command may have left, e.g. analyze's detections.csv). A kill at any moment leaves the
// previous folder or the new one, never a mix. When `dir` also holds other files (say, the
// recordings themselves, or a report) they are kept: the new entries are then swapped in one
// by one, each in one step; when one of the previous entries cannot be replaced (a file of
// another user in a sticky folder, say), those already swapped are swapped back and Commit()
// fails with the folder exactly as it was. `dir` given as a symlink to a folder is resolved:
// the target is written (symlink_target() names it), the symlink stays.
class StagedDir {
 public:
  explicit StagedDir(std::string dir, std::set<std::string> replaces = {});
  ~StagedDir();  // removes the staging folder when Commit() was not reached
  StagedDir(const StagedDir&) = delete;
  StagedDir& operator=(const StagedDir&) = delete;

  // Commit() refuses (bad input, before anything moves) when an entry it would replace is or
  // holds one of these inputs.
  void Protect(InputFiles inputs) { inputs_ = std::move(inputs); }
  // That check alone (with the names added so far and `replaces`), e.g. before a long run.
  Status CheckInputs() const;
  // `name` may hold '/' (a file in a sub-folder).
  Status Add(const std::string& name, const std::string& content);
  Status Commit();
  // The folder written when `dir` was a symlink (else empty).
  const std::string& symlink_target() const { return symlink_target_; }

 private:
  Status MoveInOneByOne();
  std::string dir_, staging_, symlink_target_;
  std::set<std::string> top_names_;  // first path component of every added file
  std::set<std::string> replaces_;
  InputFiles inputs_;
  bool committed_ = false;
};

// One output file or stream.
// - "-" (when opened with `dash_is_stdout`): standard output.
// - A target that exists and is not a regular file — a character device, a FIFO, a socket (a
//   Unix stream socket is connected to), or a symlink to one: written in place, never
//   replaced; not atomic. A block device or a folder is refused.
// - Otherwise (a regular file or none yet; a symlink is followed to its target): written to a
//   hidden temporary `.NAME.tmp-PID` beside the target and renamed over it by Commit(), so
//   the target holds the previous complete file or the new one; the temporary is removed
//   when Commit() is not reached.
// A reader that closes a pipe, FIFO or socket (EPIPE) makes Write or Commit return
// ErrorCode::kOutputClosed (the CLI stops quietly). SIGPIPE must be ignored for that.
class OutputStream {
 public:
  static Result<std::unique_ptr<OutputStream>> Open(const std::string& path,
                                                    bool dash_is_stdout = true);
  ~OutputStream();
  OutputStream(const OutputStream&) = delete;
  OutputStream& operator=(const OutputStream&) = delete;

  Status Write(std::string_view data);  // buffered (64 KiB)
  Status Flush();   // what is buffered, written now (a live reader of a stream sees it)
  Status Commit();  // flushed, renamed into place (a regular file)
  bool atomic() const { return !tmp_.empty(); }

 private:
  OutputStream() = default;
  Status WriteAll(const char* data, size_t size);
  std::string path_, target_, tmp_;
  std::string buffer_;
  int fd_ = -1;
  bool own_fd_ = false;
  bool committed_ = false;
  Status error_;
};

// The whole of `content` as one output (see OutputStream; "-" is standard output).
Status WriteOutput(const std::string& path, std::string_view content);
// The same, where "-" is a file of that name (outputs that are not streams).
Status WriteFileAtomically(const std::string& path, std::string_view content);

}  // namespace heed::io
