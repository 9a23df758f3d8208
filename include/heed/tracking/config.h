// Class-specific parameters of `heed track` (one GM-PHD filter per class), from YAML:
//
//   vehicle:    {sigma_a_mps2: 2.0, birth_vel_sd_mps: 8.0, p_detect: 0.9, meas_sd_m: 0.2}
//   pedestrian: {sigma_a_mps2: 1.0, birth_vel_sd_mps: 1.5}
//   cyclist:    {...}
//
// Keys left out keep their defaults; unknown classes or keys are errors naming the file and key.
#pragma once

#include <array>
#include <string>

#include "heed/core/config_file.h"
#include "heed/core/status.h"
#include "heed/tracking/gmphd.h"

namespace heed::tracking {

struct TrackClassOptions {
  double sigma_a_mps2 = 2.0;   // white-noise acceleration of the constant-velocity model
  double birth_weight = 0.03;  // measurement-driven birth
  double birth_pos_sd_m = 0.3;
  double birth_vel_sd_mps = 8.0;
  double p_survive = 0.99;
  double p_detect = 0.9;
  double meas_sd_m = 0.2;        // position noise per axis
  double clutter_per_m2 = 1e-3;  // false detections per square metre and scan
  double gate_sigma = 6.0;
  double prune_threshold = 1e-4;
  double merge_threshold = 4.0;
  int max_components = 300;
  double extract_threshold = 0.5;
  std::string Validate() const;
  GmPhdOptions ToFilterOptions() const;
};

struct TrackerConfig {
  // vehicle, pedestrian, cyclist
  std::array<TrackClassOptions, 3> classes{};
  static TrackerConfig Defaults();
};

// A file over options.max_yaml_bytes (default 4 MiB) is refused before parsing.
Result<TrackerConfig> LoadTrackerConfig(const std::string& path,
                                        const ConfigFileOptions& options = {});

}  // namespace heed::tracking
