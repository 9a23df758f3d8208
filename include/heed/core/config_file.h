// Reading a configuration file (topic map, tracker config, drive.yaml, sites GeoJSON,
// model.json) with a size cap: YAML and JSON parsers take 50-100 times a file's size in
// memory, so a 50 MB topics.yaml would need gigabytes. Real configuration files are kilobytes.
#pragma once

#include <cstdint>
#include <string>

#include "heed/core/status.h"

namespace heed {

enum class ConfigSyntax { kYaml, kJson, kGeoJson };

struct ConfigFileOptions {
  // Largest YAML file read (topics.yaml and its class_map, tracker config, drive.yaml):
  // yaml-cpp holds ~80 bytes per byte of text, so 4 MiB parse in well under 1 GB.
  uint64_t max_yaml_bytes = uint64_t{4} << 20;
  // Largest model.json: nlohmann::json holds a few bytes per byte of text.
  uint64_t max_json_bytes = uint64_t{64} << 20;
  // Largest sites GeoJSON: its polygons are parsed into compact tokens (bounded by
  // io::SitesOptions::max_vertices, 4 000 000), so the file itself is the main cost; 256 MiB
  // hold the vertex cap's worth of coordinates.
  uint64_t max_geojson_bytes = uint64_t{256} << 20;
  uint64_t max_bytes(ConfigSyntax s) const {
    return s == ConfigSyntax::kYaml   ? max_yaml_bytes
           : s == ConfigSyntax::kJson ? max_json_bytes
                                      : max_geojson_bytes;
  }
  std::string Validate() const;
};

// The whole file. A file over options.max_bytes(syntax) is InvalidInput naming the file, its size and
// the cap (checked before reading, and while reading a pipe); a missing or unreadable file is
// an IoError. `what` names the file's role in messages ("topic map").
Result<std::string> ReadConfigFile(const std::string& path, const std::string& what,
                                   ConfigSyntax syntax, const ConfigFileOptions& options = {});

// The error for `text` over the cap (for parsers handed text rather than a path); Ok otherwise.
Status CheckConfigSize(const std::string& path, const std::string& what, uint64_t bytes,
                       ConfigSyntax syntax, const ConfigFileOptions& options = {});

}  // namespace heed
