// Output written all or nothing: a whole folder (StagedDir) or one file (WriteFileAtomically).
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "heed/core/status.h"

namespace heed::io {

// A whole folder written all or nothing: the files go into a hidden sibling `.NAME.tmp-PID/`
// and Commit() moves the folder into place in one step — renamed when `dir` does not exist,
// swapped with the previous one (renameat2 RENAME_EXCHANGE) and the previous one removed when
// `dir` holds nothing but names this folder writes or `replaces` (files an earlier run of the
// same command may have left, e.g. analyze's detections.csv). A kill at any moment leaves the
// previous folder or the new one, never a mix. When `dir` also holds other files (say, the
// recordings themselves, or a report) they are kept: the new entries are then moved in one by
// one, each in one step (a file renamed over its previous version, a folder exchanged).
class StagedDir {
 public:
  explicit StagedDir(std::string dir, std::set<std::string> replaces = {});
  ~StagedDir();  // removes the staging folder when Commit() was not reached
  StagedDir(const StagedDir&) = delete;
  StagedDir& operator=(const StagedDir&) = delete;

  // `name` may hold '/' (a file in a sub-folder).
  Status Add(const std::string& name, const std::string& content);
  Status Commit();

 private:
  std::string dir_, staging_;
  std::set<std::string> top_names_;  // first path component of every added file
  std::set<std::string> replaces_;
  bool committed_ = false;
};

// One file written all or nothing: to a hidden temporary name beside it, then renamed into
// place; on failure nothing is left behind.
Status WriteFileAtomically(const std::string& path, const std::string& content);

}  // namespace heed::io
