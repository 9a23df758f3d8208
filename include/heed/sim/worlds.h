// A family of simulated worlds (`heed simulate --world FAMILY --seed N`): each study draws its
// site, traffic, perception, head-pose measurement and driver behaviour from the family's
// distribution, so that a method can be tuned on some families and measured on others it has
// never seen. The truth of a lap is the behaviour drawn for it, never a feature of any method.
// Independent of the default study (`study.h`), which stays byte-identical.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/sim/study.h"

namespace heed::sim {

enum class SiteKind { kTJunction, kCrossroads, kRoundabout, kCrossing, kArterial };
const char* SiteKindName(SiteKind k);

// How a low-attention lap fails. Regular laps are kEngaged.
enum class LowMode {
  kEngaged,      // regular: glances spread over the road users, checks where traffic comes from
  kDaydream,     // faces near straight ahead for long dwells, often onto a lead car
  kPhone,        // head down at a phone (pitch down, yaw near 0 or toward the console)
  kStare,        // fixed stares into directions where nothing in particular is
  kOneSide,      // engaged with one side only; the other side's road users are never checked
  kLate,         // glances only at road users that are close or have been in view for long
  kSlowPursuit,  // drowsy: the head drifts slowly after what it means to look at, never arrives
  kShifting,     // shifts gaze as often as a regular driver, but to nothing or fixed directions
};
const char* LowModeName(LowMode m);

// Everything a study of one world draws (see `DrawWorld`). Angles in degrees.
struct WorldParams {
  std::string family;
  SiteKind site = SiteKind::kTJunction;
  bool keep_left = true;          // left-hand traffic
  double approach_m = 110.0;      // ego path before the site centre
  double exit_m = 80.0;           // after it
  double v_max_mps = 10.0;
  double wait_max_s = 5.0;        // waiting at the give-way line / crossing: U(0.5, this)
  // Road users.
  double parked_density = 0.6;    // occupancy of the kerb slots
  double traffic_headway_s = 6.0; // moving vehicles per lane
  double p_lead = 0.3;            // a lead vehicle ahead of the ego in a lap
  int pedestrians = 6;            // on the sidewalks (walking or standing)
  int crossers_max = 3;           // crossing the road at the site
  int cyclists_max = 1;
  // Perception.
  double perception_hz = 10.0;
  double sensor_range_m = 45.0;
  double sensor_half_fov_deg = 75.0;
  double p_detect = 0.9;
  double position_noise_m = 0.2;
  double p_sizes = 1.0;           // width/length given
  double clutter_per_scan = 0.2;  // false detections (short ghost tracks)
  double id_switch_per_s = 0.01;
  // Head-pose measurement.
  double head_hz = 30.0;
  double head_gain = 1.0;         // head yaw = gain * gaze bearing (the eyes do the rest)
  double head_lag_s = 0.0;        // ... of the gaze this long before (the head trails the eyes)
  double head_bias_deg = 0.0;     // neutral offset left in the calibration
  double eye_offset_m = 0.0;      // drive.yaml's eye point is this far off the true one
  double head_noise_deg = 1.5;
  double outlier_rate = 0.01;
  double low_confidence_rate = 0.02;
  double dropout_beyond_deg = 60.0;
  double gap_rate_per_s = 0.05;
  bool has_pitch = true;          // head.csv carries pitch_deg
  // Drivers.
  int drivers = 5;
  int laps_per_driver = 5;
  double low_share = 0.4;
  std::vector<std::pair<LowMode, double>> low_modes;  // weights of the failure modes
  // Regular drivers' style: long looks at road users (dwell medians 1-2.2 s) and glances at the
  // mirrors and the instruments instead of checks into random directions (family `fast`).
  bool long_looks_and_mirrors = false;
};

// The named families: `junction`, `crossroads`, `roundabout`, `crossing`, `harsh`, `sparse`,
// `arterial`, `fast` (inattention that is not slow: low drivers shift gaze as often as regular
// ones, to nothing or fixed directions; regular ones hold long looks on road users and glance at
// mirrors and instruments; head 15-60 Hz).
std::vector<std::string> WorldFamilies();
// One study's world, drawn from `family` with `seed`; an unknown family is an error.
Result<WorldParams> DrawWorld(const std::string& family, uint64_t seed);

// Writes OUT/drive_<driver>/..., OUT/sites.geojson, OUT/truth.csv
// (driver,lap,attention,scenario,behaviour) and OUT/world.txt (the parameters drawn).
Result<StudySummary> WriteWorldStudy(const std::string& out_dir, const WorldParams& world,
                                     uint64_t seed, const Progress& progress = nullptr);

}  // namespace heed::sim
