// Writes a set of files into a folder all or nothing: each file goes to a hidden temporary
// name first and is renamed into place only when every file has been written.
#pragma once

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

// One file written all or nothing: to a hidden temporary name beside it, then renamed into
// place; on failure nothing is left behind.
Status WriteFileAtomically(const std::string& path, const std::string& content);

}  // namespace heed::io
