// Writes a set of files into a folder all or nothing: each file goes to a hidden temporary
// name first and is renamed into place only when every file has been written.
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "heed/core/status.h"

namespace heed::io {

class OutputDir {
 public:
  explicit OutputDir(std::string dir) : dir_(std::move(dir)) {}
  ~OutputDir();  // removes temporaries when Commit() was not reached
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  Status Add(const std::string& name, const std::string& content);
  Status Commit();

 private:
  std::string dir_;
  std::vector<std::pair<std::string, std::string>> pending_;  // temp path, final path
  bool committed_ = false;
};

// A whole folder written all or nothing: the files go into a hidden sibling `.NAME.tmp-PID/`
// and Commit() moves the folder into place in one step — renamed when `dir` does not exist,
// swapped with the previous one (renameat2 RENAME_EXCHANGE) and the previous one removed when
// `dir` holds nothing but names this folder writes. A kill at any moment leaves the previous
// folder or the new one, never a mix. When `dir` also holds other files (say, the recordings
// themselves) they are kept: the new files are renamed in one by one, as io::OutputDir does.
class StagedDir {
 public:
  explicit StagedDir(std::string dir);
  ~StagedDir();  // removes the staging folder when Commit() was not reached
  StagedDir(const StagedDir&) = delete;
  StagedDir& operator=(const StagedDir&) = delete;

  // `name` may hold '/' (a file in a sub-folder).
  Status Add(const std::string& name, const std::string& content);
  Status Commit();

 private:
  std::string dir_, staging_;
  std::set<std::string> top_names_;  // first path component of every added file
  bool committed_ = false;
};

// One file written all or nothing: to a hidden temporary name beside it, then renamed into
// place; on failure nothing is left behind.
Status WriteFileAtomically(const std::string& path, const std::string& content);

}  // namespace heed::io
