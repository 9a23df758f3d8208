// What the head rests on (`--method heed`, issue #20): the conditioned yaw cut into fixations at
// saccades, each fixation explained by the best of a road user's bearing trajectory (scaled by the
// head's gain and delayed by its lag), the road ahead, a constant direction with nothing there,
// head down; and the head's gain and lag estimated from the drive itself, without labels.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace heed::attention {

struct FixationOptions {
  // Saccades: the yaw speed over +-speed_half_window_s at least saccade_deg_s, and above the
  // head's noise (saccade_noise_k noise sds over the window).
  double speed_half_window_s = 0.1;
  double saccade_deg_s = 30.0;
  double saccade_noise_k = 3.0;
  double min_fixation_s = 0.12;  // shorter runs between saccades are part of the saccade
  double max_gap_s = 0.25;       // a gap in the head data ends a fixation
  // Explaining a fixation.
  double user_rms_deg = 2.5;         // RMS residual to a road user's trajectory at most this ...
  double noise_rms_k = 1.5;          // ... plus this many noise sds
  double user_cover = 0.6;           // the road user seen over at least this share of it
  double constant_margin_deg = 0.3;  // a road user beats a constant unless worse by this
  double pursuit_sweep_deg = 3.0;    // the scaled bearing moving this far: pursuit, else still
  double ahead_deg = 7.0;            // mean yaw within this of the (scaled) road ahead: ahead
  double down_share = 0.5;           // head down over this share of a fixation: down
  double constant_rms_deg = 2.0;     // a constant's RMS at most this (+ noise): a look at nothing
  double off_axis_deg = 10.0;        // ... this far off the road ahead: an off-axis look
  double track_max_gap_s = 0.6;      // a road user's bearing interpolated across gaps this short
  // The head's gain and lag, estimated per drive on this grid.
  double gain_min = 0.6, gain_max = 1.0, gain_step = 0.02;
  double lag_max_s = 0.3, lag_step_s = 0.02;
  double calib_sigma_deg = 1.0;  // kernel on the residual to moving road users' bearings
  double calib_min_off_deg = 8.0;  // only samples this far off the road ahead
  std::string Validate() const;
};

// A confirmed road user's bearing trajectory from the eye point (time order).
struct SceneTrack {
  int64_t id = -1;
  bool moving = false;  // moving in the map frame
  std::vector<double> t, bearing_rad, half_width_rad;
  // Bearing and half-width at q (linear between detections at most max_gap_s apart).
  bool At(double q, double max_gap_s, double* bearing, double* half_width) const;
};

// The head of one case as the fixation analysis sees it: per conditioned sample, its time, yaw,
// whether the head is down, and the road ahead's span of bearings (lo <= hi).
struct SceneHead {
  std::vector<double> t, yaw_rad, ahead_lo_rad, ahead_hi_rad;
  std::vector<uint8_t> down;
  double noise_deg = 0.0;  // the yaw's measurement noise (one sample's sd)
};

struct HeadCalibration {
  double gain = 1.0, lag_s = 0.0, bias_deg = 0.0;
  double support_s = 0.0;  // head time on moving road users at the chosen values
};

enum class Content : uint8_t { kPursuit, kStillUser, kAhead, kNothing, kUnexplained, kDown };
const char* ContentName(Content c);

struct Fixation {
  size_t begin = 0, end = 0;  // samples [begin, end) of the SceneHead
  double t0 = 0, t1 = 0;
  Content content = Content::kUnexplained;
  int64_t track = -1;             // the road user, for kPursuit and kStillUser
  double user_rms_deg = -1;       // best road user's RMS residual (-1: none in view)
  double constant_rms_deg = 0.0;  // RMS about the fixation's mean yaw
  bool off_axis = false;          // mean yaw off the road ahead by off_axis_deg
  int side = 0;                   // +1 off the road ahead to the left, -1 right (off_axis)
  bool moving_user = false;       // the road user explaining it moves in the map frame
  // Moving road users in view during it beyond the road ahead (by off_axis_deg), per side.
  bool demand_left = false, demand_right = false;
};

// Fixations of a head (samples [0, n)), cut at saccades and gaps.
std::vector<Fixation> SegmentFixations(const SceneHead& head, const FixationOptions& o);

// Gain, lag and bias that put the most fixation time on moving road users' scaled, delayed
// bearings (grid search; label-free). Scenes are the cases of one drive.
struct Scene {
  SceneHead head;
  std::vector<SceneTrack> tracks;
  std::vector<Fixation> fixations;
};
HeadCalibration CalibrateHead(const std::vector<Scene>& scenes, const FixationOptions& o);

// Fills each fixation's content given the calibration.
void ExplainFixations(const SceneHead& head, const std::vector<SceneTrack>& tracks,
                      const HeadCalibration& cal, const FixationOptions& o,
                      std::vector<Fixation>* fixations);

// Per case: shares of fixation time by content, road users looked at, looks at nothing.
struct ContentEvidence {
  double fixation_s = 0.0;
  double pursuit_share = 0, still_user_share = 0, ahead_share = 0, nothing_share = 0,
         unexplained_share = 0, down_share = 0;
  size_t users_looked = 0;      // distinct road users explaining a fixation
  size_t nothing_looks = 0;     // off-axis fixations at nothing
  size_t fixations = 0;
  // Road users that move vs road users that never move (parked cars, roadside objects).
  double moving_user_share = 0, static_user_share = 0;
  // Sides: fixation time off-axis to the left / right (any content), and the fixation time
  // during which moving road users were in view beyond the road ahead on that side.
  double look_left_s = 0, look_right_s = 0, demand_left_s = 0, demand_right_s = 0;
  double user_share() const { return pursuit_share + still_user_share; }
};
ContentEvidence SummariseFixations(const std::vector<Fixation>& fixations);

// How evenly the head covered both sides where there was something to see: with moving road
// users beyond the road ahead on both sides for at least min_demand_s of fixation time each,
// min(look left, look right) / max(look left, look right) (0: one side only); otherwise 1.
double SideCoverage(const ContentEvidence& e, double min_demand_s = 1.0);

}  // namespace heed::attention
