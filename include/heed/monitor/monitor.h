// docs/method.md M11: the live monitor. A causal, incremental rules engine fed one input at a time
// in time order (head samples, perception time steps, ego poses, and AdvanceTo for the timers); it
// emits warning events (t, level, kind, detail). No ROS, no I/O.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "heed/attention/gaze.h"
#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::monitor {

// kObjectAware is M11. kHeadOnly is a head-only monitor in the style of openpilot's driver
// monitoring: away = |yaw| > away_yaw_deg or pitch < away_pitch_deg, no road users, so no
// `unattended` rule and no glance needed for a reset.
enum class Policy : uint8_t { kObjectAware = 0, kHeadOnly = 1 };
const char* PolicyName(Policy p);
// "object-aware" or "head-only"; false for anything else.
bool ParsePolicy(const std::string& name, Policy* out);

struct MonitorOptions {
  Policy policy = Policy::kObjectAware;
  // Head samples (M3 step 1 only): kept when yaw is finite and confidence >= this.
  double min_confidence = 0.5;
  double sample_hold_s = 0.5;      // a sample's state holds until the next one, at most this
  double run_max_gap_s = 0.5;      // a gap of more than this between kept samples ends a run
  // Away: pitch below away_pitch_deg, or |yaw| above away_yaw_deg and not within
  // glance_off_axis_deg (M5 FV/PV) of a road user in the ROI of the latest perception step at
  // or before the sample, not older than perception_max_age_s.
  double away_pitch_deg = -20.0;
  double away_yaw_deg = 20.0;
  double glance_off_axis_deg = 10.0;
  double perception_max_age_s = 0.5;
  // Not M11 (off by default): a turned head is attention only when within FV/PV of a road user
  // that counts for `unattended` (pedestrian, cyclist, moving vehicle at a site), not of a
  // parked car.
  bool excuse_relevant_only = false;
  double look_back_s = 0.2;        // an away run ends at the first on-road sample this long
                                   // after the first on-road sample of its stretch
  double distraction_s = 3.0;      // Euro NCAP long distraction
  double vats_window_s = 30.0;     // Euro NCAP visual attention time sharing
  double vats_away_s = 10.0;
  // unattended: a pedestrian (cyclists too when gaze.cyclists_as_pedestrians), or a moving
  // vehicle while the ego is at a site, in the ROI this long without an FV/PV glance.
  double unattended_s = 2.0;
  double moving_min_speed_mps = 1.5;   // a vehicle moves when its speed over ground is above
  double speed_window_s = 0.5;         // speed over at least this much of the track's history
  // Road users are followed by track id when the detection has one (id >= 0), else by
  // nearest-neighbour association in the map frame to an id-less track of the same class
  // within association_radius_m. A track not seen for track_max_miss_s is dropped; its ROI
  // stretch survives missed or out-of-ROI steps up to that long.
  double association_radius_m = 2.0;
  double track_max_miss_s = 0.5;
  double unavailable_after_s = 2.0;    // timer after the last kept head sample
  // Escalation: low -> high when not answered (on the road answer_on_road_s, every unattended
  // road user glanced at) within answer_within_s, or when a second kind joins; reset after
  // reset_on_road_s on the road with every unattended road user glanced at.
  double answer_on_road_s = 1.0;
  double answer_within_s = 3.0;
  double reset_on_road_s = 3.0;
  attention::GazeOptions gaze;  // ROI (M4) and object radii (M5)
  std::string Validate() const;
};

enum class Level : uint8_t { kInfo = 0, kLow = 1, kHigh = 2 };
const char* LevelName(Level l);

// Rule kinds (level column `info`) and level changes (`warning` with level low/high, `reset`
// with level info).
enum class Kind : uint8_t {
  kDistraction = 0,
  kVats = 1,
  kUnattended = 2,
  kUnavailable = 3,
  kRestored = 4,
  kWarning = 5,
  kReset = 6,
};
const char* KindName(Kind k);

struct MonitorEvent {
  double t = 0.0;  // stream time of the change (a timer's own time for timers)
  Level level = Level::kInfo;
  Kind kind = Kind::kDistraction;
  std::string detail;  // no commas
};
// "t,level,kind,detail" without a newline; t with 6 decimals.
std::string FormatEvent(const MonitorEvent& e);
inline constexpr const char* kEventsHeader = "t,level,kind,detail";

// A road user of the latest perception step, for displays.
struct RoadUserView {
  int64_t track = 0;
  ObjectClass cls = ObjectClass::kUnknown;
  double x_m = 0.0, y_m = 0.0;  // vehicle frame
  bool in_roi = false;
  bool relevant = false;    // counts for `unattended` (pedestrian, or moving vehicle at a site)
  bool glanced = false;     // within FV/PV of the latest head sample
  bool unattended = false;  // flagged and not glanced at since
};

// What the engine knows now (for a dashboard).
struct MonitorState {
  double stream_t = kNaN;
  double head_t = kNaN, yaw_deg = kNaN, pitch_deg = kNaN;  // latest kept head sample
  bool away = false;          // latest kept sample's state
  bool in_run = false;        // an away run is open
  bool available = false;     // a kept sample within unavailable_after_s
  Level level = Level::kInfo;
  double step_t = kNaN;       // latest perception step
  std::vector<RoadUserView> users;
};

struct MonitorCounts {
  size_t head = 0, head_kept = 0, steps = 0, detections = 0, ego = 0;
  size_t events = 0;
};

class Monitor {
 public:
  // `sites` in the map frame (empty: everywhere is a site); `eye_m` the driver's eye point in
  // the vehicle frame. Options must be valid (Validate()).
  Monitor(const MonitorOptions& options, std::vector<Site> sites, Vec2 eye_m);

  // Inputs, in non-decreasing time across all kinds (an error otherwise; the engine is left
  // unchanged). A perception step is every detection of one time t (may be empty).
  Status OnHead(const HeadSample& h);
  Status OnPerception(double t, std::span<const Detection> detections);
  Status OnEgo(const EgoPose& e);
  // Stream time moves on to t without an input: fires the timers it passes.
  Status AdvanceTo(double t);

  // Events emitted since the last call, in time order.
  std::vector<MonitorEvent> TakeEvents();
  const MonitorState& state() const { return state_; }
  const MonitorCounts& counts() const { return counts_; }
  const MonitorOptions& options() const { return o_; }

 private:
  struct Track {
    int64_t key = 0;  // track id, or a negative synthetic id for id-less tracks
    ObjectClass cls = ObjectClass::kUnknown;
    double last_seen_t = 0.0;
    Detection det;           // latest detection (vehicle frame)
    Vec2 map_m;              // latest position in the map frame
    std::deque<std::pair<double, Vec2>> history;  // (t, map position), for the speed
    double roi_since_t = kNaN;      // start of the current relevant-in-ROI stretch
    double roi_last_t = kNaN;       // last step it was relevant and in the ROI
    double last_glance_t = kNaN;    // last FV/PV glance
    bool in_roi = false, relevant = false, moving = false;
    bool unattended = false;        // flagged, not yet glanced at
  };

  Status Enter(double t, const char* what);
  void FireTimers(double t_exclusive);
  void Emit(double t, Level level, Kind kind, std::string detail);
  // A rule became true at t: raises or escalates the warning.
  void RuleFired(double t, Kind kind, std::string detail);
  void SetLevel(double t, Level level, const std::string& why);
  bool Away(const HeadSample& h) const;
  void UpdateGlances(double t, double yaw_rad);
  void CheckAnswerAndReset(double t);
  // The ego in the map frame at t (the identity before the first ego pose).
  EgoPose EgoAt(double t) const;
  bool EgoAtSite(double t) const;
  bool PendingUnattended() const;
  void AddAwayInterval(double a, double b);

  MonitorOptions o_;
  std::vector<Site> sites_;
  Vec2 eye_m_;
  double stream_t_ = -std::numeric_limits<double>::infinity();

  // Head.
  bool have_kept_ = false;
  double last_kept_t_ = kNaN;
  bool last_away_ = false;
  bool unavailable_ = false;      // the unavailable timer fired and no kept sample since
  bool in_run_ = false;
  double run_start_t_ = kNaN;
  bool run_distracted_ = false;
  double stretch_start_t_ = kNaN;  // first on-road sample of the current on-road stretch
  std::deque<std::pair<double, double>> away_intervals_;  // within the vats window
  double away_in_window_s_ = 0.0;
  bool vats_active_ = false;
  bool glanced_any_ = false;       // the latest kept sample is within FV/PV of a road user

  // Perception.
  double step_t_ = kNaN;
  std::unordered_map<int64_t, Track> tracks_;
  int64_t next_synthetic_ = -2;
  double last_pending_cleared_t_ = -std::numeric_limits<double>::infinity();

  // Ego.
  bool have_ego_ = false;
  EgoPose ego_, ego_prev_;
  bool have_ego_prev_ = false;

  // Warning.
  Level level_ = Level::kInfo;
  uint32_t kinds_mask_ = 0;       // kinds in the current warning
  double warn_t_ = kNaN;          // last raise (or re-arm) of the warning
  bool answered_ = false;

  MonitorState state_;
  MonitorCounts counts_;
  std::vector<MonitorEvent> events_;
};

}  // namespace heed::monitor
