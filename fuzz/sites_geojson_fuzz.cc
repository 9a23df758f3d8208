// The sites GeoJSON (in-memory entry point).
#include "fuzz/fuzz_util.h"
#include "heed/io/sites.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)heed::io::ParseSitesGeoJson(std::string(heed::fuzz::AsText(data, size)), "sites.geojson");
  return 0;
}
