// Attention evidence beyond the paper (`heed analyze --method heed`): per road user, whether
// and when the driver looked at it, with the head directed at it rather than merely facing
// forward, weighted by how much the road user matters; per case, the relevance-weighted share
// of road users looked at on each side, and a label-free decision on it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "heed/attention/conditioning.h"
#include "heed/attention/fixations.h"
#include "heed/attention/metrics.h"
#include "heed/core/drive.h"

namespace heed::attention {

struct EvidenceOptions {
  // Looking at a road user.
  double min_dwell_s = 0.3;  // looked at: directed FV time + pv_weight * PV time >= this
  double pv_weight = 0.5;
  int min_track_detections = 3;  // fewer ROI detections: not a confirmed road user
  // What does not count as looking.
  double head_down_pitch_deg = -25.0;  // head pitched further down: eyes off the road
  double head_down_window_s = 0.2;     // a head-down sample this close marks a detection
  double hold_range_deg = 6.0;         // head yaw moving less than this ...
  double hold_s = 2.0;                 // ... for this long, ...
  double hold_forward_deg = 12.0;      // ... near straight ahead, is a forward hold
  double incidental_weight = 0.25;     // an alignment during a forward hold counts this much
  double side_look_deg = 12.0;         // head yaw beyond this from the path ahead: a side look
  double path_ahead_m = 12.0;          // the path ahead: where the ego is this far further on
  // ... up to this far on: the road ahead is the span of bearings of the driven path between
  // path_ahead_m and path_ahead_far_m (a driver following the road through a turn looks
  // somewhere along it, 1-2 s ahead); path_ahead_far_m <= path_ahead_m: one point.
  double path_ahead_far_m = 16.0;
  // Following a road user with the head (smooth pursuit).
  double pursuit_min_s = 0.5;
  double pursuit_min_sweep_deg = 3.0;
  // Relevance of a road user.
  double vulnerable_weight = 2.0;  // pedestrians and cyclists
  double moving_weight = 1.5;      // moving in the map frame
  double moving_speed_mps = 1.0;
  double near_path_weight = 2.0;  // vulnerable road user within the ego's path corridor
  double near_path_half_width_m = 2.5;
  double proximity_scale_m = 10.0;  // weight * scale / (scale + closest distance)
  double head_down_scale = 0.2;  // eyes_up = 1 - head_down_share / this (reported component)
  // --method heed: regular when the content score reaches this; NaN (the default): the boundary
  // between the two means of the study's scores (relative, like the paper's cascade).
  double regular_threshold = kNaN;
  // Engagement with the scene (head sample by head sample; see docs/method.md). A head sample
  // is on a road user when its yaw is within on_user_deg + gain_slack * |bearing| of the road
  // user's edge (the head turns less far than the eyes: gains down to ~0.85 are covered).
  double on_user_deg = 5.0;
  double gain_slack = 0.15;
  double min_track_span_s = 1.0;     // a road user is in view at least this long (not clutter)
  double frame_max_age_s = 0.35;     // a head sample uses the perception step this recent
  double ahead_deg = 7.0;            // within this of the path ahead: on the road ahead
  double min_glance_s = 0.15;        // an alignment shorter than this is a sweep past
  double follow_rate_deg_s = 5.0;    // the road user's bearing moving faster than this ...
  double follow_ratio = 0.4;         // ... needs the head to move at least this share along
  double static_glance_max_s = 2.5;  // a still look at a still road user counts up to this
  double rest_s = 1.5;               // on nothing (not ahead, no road user) this long: a rest
  double side_demand_s = 2.0;        // moving road users this long on each side: check both
  bool side_demand_crossing = true;  // ... only those moving across the ego's heading
  // A look counts for a side of the car only beyond both the car's axis and the path ahead (in a
  // turn the head follows the road into it: that is not a look to the inside of the turn).
  bool side_beyond_path = true;
  double shift_deg = 8.0;         // a gaze shift: the smoothed yaw moves this far ...
  double shift_window_s = 0.25;   // ... within this time
  double shift_smooth_s = 0.15;   // smoothing of the yaw for shifts and still holds
  double still_off_s = 2.0;       // off the road ahead, yaw within hold_range_deg this long
  double saccade_window_s = 0.3;  // yaw velocity over this window (smoothed yaw) ...
  double travel_min_deg_s = 8.0;  // ... at least this is head travel ...
  double saccade_deg_s = 35.0;    // ... and at least this is a saccade
  // Noisy heads (issue #12, sixth pass): with the head's measured noise sd (HeadContext::
  // yaw_noise_deg), travel is also at least travel_noise_k sds over saccade_window_s, and a
  // hold's range (forward and still holds) at least hold_noise_k sds.
  double travel_noise_k = 4.0;
  double hold_noise_k = 10.0;
  // --method heed decides a case only with head data over at least this share of its time
  // (HeadContext time, gaps beyond 0.2 s not counted) and at least min_detections road-user
  // detections in the ROI; otherwise it is "insufficient".
  double min_head_time_share = 0.5;
  // The decision (each component scaled so that 0.5 is its pass mark):
  //   scanning  = shift_rate_per_min / shift_rate_scale   (>= 25 gaze shifts a minute;
  //               60, >= 30, before issue #12's fifth pass)
  //   stares    = 1 - still_off_share / still_off_scale   (<= 20 % of the time in still holds
  //               off the road ahead that follow nothing)
  //   forward   = 1 - forward_hold_share / engaged_hold_scale  (<= 70 % in forward holds;
  //               1.4 since issue #12's fifth pass, chosen on the tuning worlds)
  //   eyes_up   = 1 - head_down_share / head_down_scale   (<= 10 % head down)
  //   both_ways = min(engaged left, engaged right) / both_sides_engaged_scale (>= 2 % of the
  //               time each side), only when moving road users were on both sides
  //   saccades  = saccade_share / saccade_scale  (>= 40 % of the head's travel saccadic;
  //               chosen on the tuning worlds in issue #12's third pass, docs/method.md)
  // Chosen on the junction, crossroads and crossing worlds only (docs/method.md).
  double shift_rate_scale = 50.0;
  double still_off_scale = 0.4;
  double engaged_hold_scale = 1.4;
  double both_sides_engaged_scale = 0.04;
  double saccade_scale = 0.8;
  // What the head rests on (issue #20): fixations explained by content; this decides.
  FixationOptions fixation;
  // The decision's score of a case (issue #20, second pass): content_score / content_scale +
  // timing_score / timing_scale (each in units of the gap between a study's two means on heed's
  // own worlds: equal weight to the two kinds of evidence), split within the study by two means;
  // the boundary kept within [boundary_min, boundary_max] (the range of the boundaries over
  // heed's own world studies), so that a study of attentive drivers only is not cut in two.
  double content_scale = 3.0;
  double timing_scale = 0.8;
  double boundary_min = -1.0;
  double boundary_max = -0.55;
  // The content score: a look at a road user that never moves counts static_weight of a look at
  // a moving one; side_weight * log(side coverage + side_floor) is added.
  double static_weight = 0.5;
  double side_weight = 1.0;
  double side_floor = 0.1;
  double side_min_demand_s = 1.0;  // moving road users this long beyond the road ahead, per side
  std::string Validate() const;
};

// One road user (a track id) inside one case.
struct ObjectEvidence {
  int64_t id = -1;
  ObjectClass cls = ObjectClass::kUnknown;
  size_t n_detections = 0;  // ROI detections
  double first_seen_t = 0.0, last_seen_t = 0.0;
  double fv_s = 0.0, pv_s = 0.0;  // time in FV / PV with head data (any alignment)
  double directed_s = 0.0;        // FV + pv_weight * PV, weighted by how directed the head was
  bool looked_at = false;
  double first_glance_t = kNaN;  // first directed FV/PV detection
  double time_to_first_glance_s = kNaN;
  double unobserved_s = 0.0;  // time in the ROI before the first glance (all if never)
  double pursuit_s = 0.0;
  double min_distance_m = 0.0;
  double speed_mps = 0.0;  // in the map frame
  bool near_path = false;
  int side = 0;  // +1 left, -1 right (mean lateral position)
  double relevance = 0.0;
};

struct CaseEvidence {
  double evidence = 0.0;  // mean of the two sides' weighted shares (one side if alone)
  double evidence_left = kNaN, evidence_right = kNaN;
  double evidence_vehicle = kNaN, evidence_pedestrian = kNaN;
  size_t n_objects = 0;
  double mean_time_to_first_glance_s = kNaN;
  double pursuit_share = 0.0;       // relevance share of road users followed by the head
  double head_down_share = 0.0;     // share of head samples looking down
  double forward_hold_share = 0.0;  // share of time in forward holds
  double look_left_share = 0.0;     // share of head samples looking left / right
  double look_right_share = 0.0;
  double side_balance = 0.0;     // min / max of the two: 0 = one side only
  double attention_score = 0.0;  // see EvidenceOptions
  std::string limiting;          // the component that sets the score
  // The timing components' score (min of the scaled components, 0.5 each's pass mark) and the
  // component that sets it: scanning, stares, forward, eyes_up, saccades, both_ways.
  double timing_score = 0.0;
  std::string timing_limiting;
  double content_score = 0.0;  // ContentScore of `content`
  // Engagement with the scene (shares of the head time in the case).
  double head_time_s = 0.0;
  double engaged_share = 0.0;        // on a road user off the road ahead, and following it
  double roi_engaged_share = 0.0;    // the same, the road user in the ROI (M4)
  double incidental_share = 0.0;     // aligned with a moving road user the head did not follow
  double ahead_share = 0.0;          // on the road ahead (a lead vehicle included)
  double nothing_share = 0.0;        // neither the road ahead nor a road user
  double rest_share = 0.0;           // in runs on nothing of at least rest_s
  double head_noise_deg = 0.0;       // the head yaw's measurement noise over the drive (deg)
  double available_share = 0.0;      // a confirmed road user in the ROI off the road ahead
  double glance_rate_per_min = 0.0;  // glances at road users (off the road ahead) per minute
  double shift_rate_per_min = 0.0;   // gaze shifts (shift_deg within shift_window_s) per minute
  double still_off_share = 0.0;      // still holds off the road ahead (not following anything)
  size_t users_glanced = 0, users_present = 0;
  bool both_sides_demanded = false;
  double engaged_left_share = 0.0, engaged_right_share = 0.0;  // incl. side looks
  // Time with a confirmed road user beyond the road ahead on each side (what there was to see).
  double present_left_share = 0.0, present_right_share = 0.0;
  double saccade_share = 1.0;  // share of the head's yaw travel made fast (saccades)
  // What the head rests on (fixations.h): the drive's head calibration and the case's content.
  HeadCalibration calibration;
  ContentEvidence content;
  std::vector<ObjectEvidence> objects;
};

// Head context of a drive: head-down samples, and the head yaw relative to the path ahead
// (the bearing of where the ego is path_ahead_m further on, from ego.csv): forward holds and
// side looks. Keeps a reference to `head`.
class HeadContext {
 public:
  HeadContext(std::vector<double> down_t, std::vector<double> pitch_t, const ConditionedHead& head,
              const std::vector<EgoPose>& ego, const EvidenceOptions& options);
  bool HeadDownAt(double t) const;
  bool InForwardHold(double t) const;
  // Shares over [t0, t1].
  double HeadDownShare(double t0, double t1) const;
  double ForwardHoldShare(double t0, double t1) const;
  // Shares of conditioned samples in [t0, t1] looking left (> deg) and right (< -deg).
  std::pair<double, double> SideShares(double t0, double t1, double deg) const;
  const ConditionedHead& head() const { return *head_; }
  // Conditioned yaw off the road ahead (0 inside its span), per conditioned sample.
  const std::vector<double>& rel_yaw() const { return rel_yaw_; }
  // The road ahead's span of bearings at each conditioned sample, and how far `angle` lies off
  // it at sample i (signed, 0 inside).
  const std::vector<double>& ahead_lo() const { return ahead_lo_; }
  const std::vector<double>& ahead_hi() const { return ahead_hi_; }
  double OffRoadAhead(size_t i, double angle) const;
  // The conditioned yaw's measurement noise over the drive (deg, one sample's sd).
  double yaw_noise_deg() const { return noise_deg_; }

 private:
  std::vector<double> down_t_;   // times of head-down samples
  std::vector<double> pitch_t_;  // times of samples with a pitch
  std::vector<std::pair<double, double>> holds_;
  const ConditionedHead* head_;
  std::vector<double> ahead_lo_, ahead_hi_;  // the road ahead's span, per sample
  std::vector<double> rel_yaw_;              // conditioned yaw off that span, per sample
  std::vector<double> rel_point_;  // conditioned yaw minus the path-ahead bearing, per sample
  double window_s_;
  double noise_deg_ = 0.0;
};

// The fixation scene of one case: its head samples in [t_start, t_end] (with the road ahead and
// head-down flags) and its confirmed road users' bearing trajectories, fixations segmented.
Scene SceneOf(const std::vector<DetectionGaze>& detections, const std::vector<EgoPose>& ego,
              const HeadContext& head, double t_start, double t_end, const EvidenceOptions& options);

// The content decision's score of a case (higher: more attentive).
double ContentScore(const ContentEvidence& c, const EvidenceOptions& o = {});

// Evidence of one case from its detections (DetectionGaze with positions) and the ego poses.
CaseEvidence ComputeCaseEvidence(const std::vector<DetectionGaze>& detections,
                                 const std::vector<EgoPose>& ego, const HeadContext& head,
                                 double t_start, double t_end, const EvidenceOptions& options);

}  // namespace heed::attention
