// Sites (docs/method.md M2): a GeoJSON FeatureCollection of Polygon (or MultiPolygon) features with
// properties.name, in the map frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::io {

// Parsed in bounded memory: the coordinates go straight into compact tokens (~20 B per vertex;
// the rest of the file into nlohmann's tree), so the peak is about the file's size + 36 B per
// vertex; beyond `max_vertices` (counted as coordinate numbers / 2) it is an error, and running
// out of memory is an error too, not an abort.
struct SitesOptions {
  uint64_t max_vertices = 4'000'000;  // all polygons together
  std::string Validate() const;
};
Result<std::vector<Site>> ReadSitesGeoJson(const std::string& path,
                                           const SitesOptions& options = {});
Result<std::vector<Site>> ParseSitesGeoJson(const std::string& text, const std::string& path,
                                            const SitesOptions& options = {});

Status WriteSitesGeoJson(const std::string& path, const std::vector<Site>& sites);

}  // namespace heed::io
