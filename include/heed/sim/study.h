// A simulator of the paper's study (a T-junction site, 7 drivers, 25 laps) that writes drive
// folders (docs/method.md M2) plus the truth per lap. Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::sim {

// How the simulated driver uses their head in a lap.
enum class Behaviour {
  kAttentive,  // looks at road users (and follows them), scans, checks the road ahead
  kLookAway,   // holds the road ahead for long dwells, looks away to the sides
  kDaydream,   // faces forward almost all the time: the head points at the road ahead only
  kPhone,      // glances down at a phone (pitch down, yaw near 0) for seconds at a time
  kOneSide,    // attentive, but to one side only (left or right)
};
const char* BehaviourName(Behaviour b);

struct LapPlan {
  int lap = 1;
  bool regular = true;      // truth: regular (true) or low (false) attention
  bool scenario_ii = false; // pedestrians at the site (Scenario II) or vehicles only (I)
  Behaviour behaviour = Behaviour::kAttentive;  // kAttentive for regular laps
};

struct DriverPlan {
  std::string driver;
  std::vector<LapPlan> laps;
};

// The paper's Table II: A-G, 25 laps, 10 of them low; 10 Scenario II laps drawn by `seed`.
// Low laps look away (the paper's inattention); with `hard`, each low lap instead draws one of
// look-away, daydreaming forward, phone glances and one-side checks.
std::vector<DriverPlan> PaperStudyPlan(uint64_t seed, bool hard = false);
// One driver ("L") with more laps than `hours` of driving need (set StudyOptions::max_drive_s
// to end the drive at the duration); ~40 % low laps, ~40 % Scenario II.
std::vector<DriverPlan> LongDrivePlan(double hours, uint64_t seed);

// The T-junction site polygon (map frame) the simulated route passes once per lap.
Site JunctionSite();

struct StudyOptions {
  uint64_t seed = 1;
  std::vector<DriverPlan> drivers;  // empty: PaperStudyPlan(seed, hard)
  bool hard = false;                // the hard low-attention behaviours (see PaperStudyPlan)
  double head_rate_hz = 30.0;
  double perception_rate_hz = 10.0;
  double ego_rate_hz = 10.0;
  double start_time_s = 1600000000.0;
  double max_drive_s = 0.0;  // > 0: a drive ends with the lap that reaches this duration
  // Perception.
  double sensor_range_m = 40.0;
  double sensor_half_fov_deg = 80.0;  // three front cameras
  double p_detect_vehicle = 0.92;
  double p_detect_pedestrian = 0.85;
  double position_noise_m = 0.15;
  double false_detections_per_scan = 0.2;
  double unknown_class_per_scan = 0.05;
  // Head pose.
  double head_noise_deg = 1.5;
  double head_outlier_rate = 0.015;
  double head_low_confidence_rate = 0.03;
  double head_dropout_beyond_deg = 60.0;  // no face found beyond this yaw
  double head_gap_rate_per_s = 0.05;      // camera gaps (no rows) per second
  std::string Validate() const;
};

struct StudySummary {
  size_t drives = 0;
  size_t laps = 0;
  size_t head_rows = 0;
  size_t object_rows = 0;
  size_t ego_rows = 0;
  double driven_s = 0.0;
  std::vector<std::string> drive_dirs;  // one folder per driver
  std::string sites_path;
  std::string truth_path;
};

// Writes OUT/drive_<driver>/ (head.csv, objects.csv, ego.csv, drive.yaml), OUT/sites.geojson
// and OUT/truth.csv (driver,lap,attention,scenario). `progress` is called after each lap.
// How a simulated driver camera measures the head pose: camera gaps, no face beyond a yaw,
// noise, outliers and low-confidence rows. Shared by the default study and the worlds.
struct HeadMeterOptions {
  double gap_rate_per_s = 0.05;  // a camera gap starts at this rate ...
  double gap_min_s = 0.4;        // ... and lasts U(gap_min_s, gap_max_s)
  double gap_max_s = 2.0;
  double dropout_beyond_deg = 60.0;  // no face found beyond this yaw (empty yaw, confidence 0)
  double noise_deg = 1.5;
  bool has_pitch = true;             // rows carry pitch and roll
  double pitch_sd_deg = 2.0;
  double outlier_rate = 0.01;        // yaw off by U(outlier_min_deg, outlier_max_deg) either way
  double outlier_min_deg = 15.0;
  double outlier_max_deg = 45.0;
  double low_confidence_rate = 0.02;  // yaw off by N(10 deg), confidence U(0.1, 0.45)
  std::string Validate() const;
};

// The measurement of one simulated head, sample by sample (keeps the camera-gap state).
class HeadMeter {
 public:
  explicit HeadMeter(const HeadMeterOptions& options) : o_(options) {}
  // The row measured at `t` for the true yaw and the pitch the head has (degrees), `dt` after
  // the previous sample; nullopt while the camera is in a gap (no row). Draws from `rng` in a
  // fixed order, so a simulation stays deterministic per seed.
  std::optional<HeadSample> Measure(double t, double true_yaw_deg, double pitch_deg, double dt,
                                    std::mt19937_64& rng);

 private:
  HeadMeterOptions o_;
  bool in_gap_ = false;
  double gap_until_ = 0.0;
};

using Progress = std::function<void(size_t laps_done, size_t laps_total)>;
Result<StudySummary> WriteStudy(const std::string& out_dir, const StudyOptions& options,
                                const Progress& progress = nullptr);

}  // namespace heed::sim
