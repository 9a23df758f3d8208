// The reference scenario of Vo & Ma (2006) as commonly reproduced (../shared/data/README.md):
// two targets, a third spawned at k = 66, heavy clutter; Monte Carlo runs of the GM-PHD filter.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "heed/tracking/gmphd.h"

namespace heed::tracking {

struct VoMaOptions {
  int runs = 100;
  uint64_t seed = 1;
  double ospa_c = 100.0;
  double ospa_p = 1.0;
  std::string Validate() const;
};

struct VoMaSummary {
  double mean_ospa_m = 0.0;                 // over scans and runs
  double mean_abs_cardinality_error = 0.0;  // over scans and runs
  double seconds_per_scan = 0.0;            // filter time only
  std::vector<int> truth_cardinality;       // per scan
  std::vector<double> mean_cardinality;     // per scan, over runs
  std::vector<double> mean_ospa;            // per scan, over runs
};

// The filter options and models of the scenario.
GmPhdOptions VoMaFilterOptions();
Mixture VoMaBirth();

VoMaSummary RunVoMa(const VoMaOptions& options);

}  // namespace heed::tracking
