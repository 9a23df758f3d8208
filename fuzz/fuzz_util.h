// Helpers of the libFuzzer targets (fuzz/*_fuzz.cc). Most parsers take a path, so each input is
// written to a file in a scratch folder on tmpfs ($HEED_FUZZ_TMP, else /dev/shm/heed_fuzz_PID),
// rewritten for every run.
#pragma once

#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace heed::fuzz {

inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* env = std::getenv("HEED_FUZZ_TMP");
    std::string d = env != nullptr && *env != '\0'
                        ? std::string(env) + "/" + std::to_string(getpid())
                        : "/dev/shm/heed_fuzz_" + std::to_string(getpid());
    if (env != nullptr) mkdir(env, 0700);
    mkdir(d.c_str(), 0700);
    return d;
  }();
  return dir;
}

// Writes `bytes` to ScratchDir()/name (name may hold one folder level, created) and returns
// the path. Aborts when the scratch folder is unusable: that is the harness failing, not a find.
inline std::string WriteInput(const std::string& name, std::string_view bytes) {
  const std::string path = ScratchDir() + "/" + name;
  if (const size_t slash = name.find('/'); slash != std::string::npos) {
    mkdir((ScratchDir() + "/" + name.substr(0, slash)).c_str(), 0700);
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) {
    std::abort();
  }
  std::fclose(f);
  return path;
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Splits `text` at each occurrence of `sep` into at most `n` sections (the last keeps the rest).
inline std::vector<std::string_view> Sections(std::string_view text, std::string_view sep,
                                              size_t n) {
  std::vector<std::string_view> out;
  while (out.size() + 1 < n) {
    const size_t at = text.find(sep);
    if (at == std::string_view::npos) break;
    out.push_back(text.substr(0, at));
    text.remove_prefix(at + sep.size());
  }
  out.push_back(text);
  return out;
}

// A failed consistency check between two readers of the same input: a find, like a crash.
inline void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "heed fuzz: consistency check failed: %s\n", what);
    std::abort();
  }
}

}  // namespace heed::fuzz
