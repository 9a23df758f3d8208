#include "heed/core/config_file.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace heed {
namespace {
const char* SyntaxName(ConfigSyntax s) {
  return s == ConfigSyntax::kYaml ? "YAML" : s == ConfigSyntax::kJson ? "JSON" : "GeoJSON";
}
const char* OptionName(ConfigSyntax s) {
  return s == ConfigSyntax::kYaml   ? "max_yaml_bytes"
         : s == ConfigSyntax::kJson ? "max_json_bytes"
                                    : "max_geojson_bytes";
}
}  // namespace

std::string ConfigFileOptions::Validate() const {
  if (max_yaml_bytes == 0) return "max_yaml_bytes must be > 0";
  if (max_json_bytes == 0) return "max_json_bytes must be > 0";
  if (max_geojson_bytes == 0) return "max_geojson_bytes must be > 0";
  return {};
}

Status CheckConfigSize(const std::string& path, const std::string& what, uint64_t bytes,
                       ConfigSyntax syntax, const ConfigFileOptions& options) {
  const uint64_t cap = options.max_bytes(syntax);
  if (bytes <= cap) return Status::Ok();
  return InvalidInput(fmt::format(
      "{}: {} of {} bytes is over the {}-byte ({} MiB) cap on {} configuration files "
      "(ConfigFileOptions::{})",
      path, what, bytes, cap, cap >> 20, SyntaxName(syntax), OptionName(syntax)));
}

Result<std::string> ReadConfigFile(const std::string& path, const std::string& what,
                                   ConfigSyntax syntax, const ConfigFileOptions& options) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput(fmt::format("{}: {}", path, e));
  }
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) {
    return IoError(fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(errno)));
  }
  // Read in blocks up to one byte past the cap, so a pipe or a file growing meanwhile is
  // bounded as well as a regular file (whose size is known before anything is read).
  std::string text;
  char block[64 * 1024];
  for (;;) {
    const size_t n = std::fread(block, 1, sizeof block, f.get());
    if (n > 0) {
      if (text.size() + n > options.max_bytes(syntax)) {
        // The whole size for the message when the file says it (a pipe does not).
        if (std::fseek(f.get(), 0, SEEK_END) == 0) {
          const long end = std::ftell(f.get());
          if (end > 0) return CheckConfigSize(path, what, static_cast<uint64_t>(end), syntax, options);
        }
        const uint64_t cap = options.max_bytes(syntax);
        return InvalidInput(fmt::format(
            "{}: {} of more than {} bytes is over the cap on {} configuration files "
            "(ConfigFileOptions::{})",
            path, what, cap, SyntaxName(syntax), OptionName(syntax)));
      }
      text.append(block, n);
    }
    if (n < sizeof block) {
      if (std::ferror(f.get())) {
        return IoError(fmt::format("{}: cannot read the {}", path, what));
      }
      break;
    }
  }
  return text;
}

}  // namespace heed
