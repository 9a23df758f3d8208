#include "heed/sim/study.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <fmt/format.h>

#include "heed/core/angles.h"
#include "heed/io/drive_folder_writer.h"
#include "heed/io/sites.h"

namespace heed::sim {
namespace fs = std::filesystem;
namespace {

using Rng = std::mt19937_64;

double U(Rng& r, double a, double b) { return std::uniform_real_distribution<double>(a, b)(r); }
double N(Rng& r, double sd) { return std::normal_distribution<double>(0.0, sd)(r); }
bool Bern(Rng& r, double p) { return U(r, 0.0, 1.0) < p; }
int Poisson(Rng& r, double mean) { return std::poisson_distribution<int>(mean)(r); }

// --- The route: a counter-clockwise loop of four streets with rounded corners. -------------
// Streets (centre lines, map frame): A y=0 (x<0), B x=0, C y=200, D x=-250. Left-hand traffic:
// the ego drives in the lane 2 m to the left of each centre line. The T-junction is A meets B.
constexpr double kLane = 2.0;
constexpr double kParked = 5.5;
constexpr double kSidewalk = 8.0;
constexpr double kCornerR = 7.0;

struct PathPoint {
  double s, x, y, heading;
};

class Route {
 public:
  Route() {
    // Corners of the ego lane rectangle, in driving order, starting on street A.
    const Vec2 c[4] = {{-kLane, kLane}, {-kLane, 200 - kLane}, {-250 + kLane, 200 - kLane},
                       {-250 + kLane, kLane}};
    const Vec2 start{-150.0, kLane};
    std::vector<Vec2> pts;
    auto add_line = [&](Vec2 a, Vec2 b) {
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      const int n = std::max(1, static_cast<int>(len / 0.5));
      for (int i = 0; i < n; ++i) {
        const double u = static_cast<double>(i) / n;
        pts.push_back({a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)});
      }
    };
    auto add_arc = [&](Vec2 centre, double a0, double a1) {
      const int n = 24;
      for (int i = 0; i < n; ++i) {
        const double a = a0 + (a1 - a0) * i / n;
        pts.push_back({centre.x + kCornerR * std::cos(a), centre.y + kCornerR * std::sin(a)});
      }
    };
    // East along A to the junction, left turn north onto B.
    add_line(start, {c[0].x - kCornerR, c[0].y});
    add_arc({c[0].x - kCornerR, c[0].y + kCornerR}, -kPi / 2, 0.0);
    add_line({c[0].x, c[0].y + kCornerR}, {c[1].x, c[1].y - kCornerR});
    add_arc({c[1].x - kCornerR, c[1].y - kCornerR}, 0.0, kPi / 2);
    add_line({c[1].x - kCornerR, c[1].y}, {c[2].x + kCornerR, c[2].y});
    add_arc({c[2].x + kCornerR, c[2].y - kCornerR}, kPi / 2, kPi);
    add_line({c[2].x, c[2].y - kCornerR}, {c[3].x, c[3].y + kCornerR});
    add_arc({c[3].x + kCornerR, c[3].y + kCornerR}, kPi, 1.5 * kPi);
    add_line({c[3].x + kCornerR, c[3].y}, start);
    pts.push_back(start);
    double s = 0.0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (i > 0) s += std::hypot(pts[i].x - pts[i - 1].x, pts[i].y - pts[i - 1].y);
      const size_t j = std::min(i + 1, pts.size() - 1), k = j == i ? i - 1 : i;
      const double h = std::atan2(pts[j].y - pts[k].y, pts[j].x - pts[k].x);
      path_.push_back({s, pts[i].x, pts[i].y, h});
    }
    // Arc length of the corners' midpoints, for the speed profile.
    for (const Vec2& corner : c) {
      double best = 1e18, best_s = 0;
      for (const auto& p : path_) {
        const double d = std::hypot(p.x - (corner.x - (corner.x > -100 ? kCornerR : -kCornerR) * 0.3),
                                    p.y - corner.y);
        if (d < best) {
          best = d;
          best_s = p.s;
        }
      }
      corners_s_.push_back(best_s);
    }
    junction_s_ = corners_s_[0];
  }
  double length() const { return path_.back().s; }
  double junction_s() const { return junction_s_; }
  const std::vector<double>& corners_s() const { return corners_s_; }
  PathPoint At(double s) const {
    s = std::clamp(s, 0.0, length());
    const auto it = std::lower_bound(path_.begin(), path_.end(), s,
                                     [](const PathPoint& p, double v) { return p.s < v; });
    if (it == path_.begin()) return path_.front();
    const PathPoint& b = *it;
    const PathPoint& a = *(it - 1);
    const double u = b.s > a.s ? (s - a.s) / (b.s - a.s) : 0.0;
    return {s, a.x + u * (b.x - a.x), a.y + u * (b.y - a.y),
            a.heading + u * AngleDiffRad(b.heading, a.heading)};
  }

 private:
  std::vector<PathPoint> path_;
  std::vector<double> corners_s_;
  double junction_s_ = 0;
};

const Route& TheRoute() {
  static const Route r;
  return r;
}

// --- Ego timeline ----------------------------------------------------------------------------
struct EgoState {
  double t, s, x, y, heading, speed;
};

std::vector<EgoState> SimulateEgo(const Route& route, double t0, double dt, Rng& rng) {
  const double v_max = U(rng, 7.5, 9.0);
  const double v_corner = 3.0;
  const double stop_s = route.junction_s() - 9.0;  // give-way line before the junction
  const double wait_s = U(rng, 2.0, 6.0);          // waiting for a gap in B's traffic
  std::vector<EgoState> out;
  double t = t0, s = 0.0, v = 4.0;
  bool stopped = false;
  double wait_until = -1.0;
  while (s < route.length()) {
    double target = v_max;
    for (double cs : route.corners_s()) {
      const double d = std::abs(s - cs);
      target = std::min(target, v_corner + 0.25 * std::max(0.0, d - 8.0));
    }
    if (!stopped) {
      const double d = stop_s - s;
      if (d > 0) target = std::min(target, std::sqrt(2.0 * 1.2 * d));
      if (d <= 0.05) {
        stopped = true;
        wait_until = t + wait_s;
      }
    }
    if (stopped && t < wait_until) target = 0.0;
    const double a = std::clamp((target - v) / dt, -3.0, 1.5);
    v = std::max(0.0, v + a * dt);
    if (stopped && t < wait_until) v = 0.0;
    if (!stopped && s + v * dt > stop_s) v = std::max(0.0, (stop_s - s) / dt);
    const PathPoint p = route.At(s);
    out.push_back({t, s, p.x, p.y, p.heading, v});
    s += v * dt;
    t += dt;
  }
  return out;
}

// --- Road users --------------------------------------------------------------------------------
struct Agent {
  int64_t id;
  ObjectClass cls;
  const char* name;  // class name as written (aliases exercised)
  double width, length;
  Vec2 p0;           // position at t0
  Vec2 v;            // velocity (m/s)
  double t0, t_begin, t_end;  // exists in [t_begin, t_end]
  bool moving;
  Vec2 At(double t) const { return {p0.x + v.x * (t - t0), p0.y + v.y * (t - t0)}; }
};

bool NearJunction(Vec2 p, double r) { return std::hypot(p.x, p.y) < r; }

std::vector<Agent> MakeAgents(const LapPlan& plan, double t_lap0, double t_lap1, double t_junction,
                              int64_t id_base, Rng& rng) {
  std::vector<Agent> out;
  int64_t next = id_base;
  auto vehicle_name = [&]() -> const char* {
    const double u = U(rng, 0, 1);
    return u < 0.75 ? "car" : (u < 0.85 ? "van" : (u < 0.95 ? "truck" : "bus"));
  };
  auto add_vehicle = [&](Vec2 p, Vec2 v, double t0, bool moving) {
    const char* n = vehicle_name();
    const bool big = std::string_view(n) == "truck" || std::string_view(n) == "bus";
    out.push_back({next++, ObjectClass::kVehicle, n, big ? 2.5 : 1.8, big ? 9.0 : U(rng, 4.2, 5.0),
                   p, v, t0, t_lap0, t_lap1, moving});
  };
  // Parked cars along both kerbs of every street, not inside the junctions.
  struct Street {
    Vec2 a, b;
  };
  const Street streets[] = {{{-250, 0}, {0, 0}}, {{0, -150}, {0, 250}}, {{0, 200}, {-250, 200}},
                            {{-250, 200}, {-250, 0}}};
  for (const Street& st : streets) {
    const double len = std::hypot(st.b.x - st.a.x, st.b.y - st.a.y);
    const Vec2 dir{(st.b.x - st.a.x) / len, (st.b.y - st.a.y) / len};
    const Vec2 nrm{-dir.y, dir.x};
    for (double side : {-1.0, 1.0}) {
      double u = U(rng, 0, 10);
      while (u < len) {
        const Vec2 p{st.a.x + dir.x * u + nrm.x * side * kParked,
                     st.a.y + dir.y * u + nrm.y * side * kParked};
        const bool corner = std::hypot(p.x, p.y) < 14 || std::hypot(p.x, p.y - 200) < 14 ||
                            std::hypot(p.x + 250, p.y - 200) < 14 || std::hypot(p.x + 250, p.y) < 14;
        if (!corner && Bern(rng, 0.7)) add_vehicle(p, {0, 0}, t_lap0, false);
        u += U(rng, 6.0, 22.0);
      }
    }
  }
  // Moving traffic: both directions on B (the busy street), oncoming traffic elsewhere.
  auto stream = [&](Vec2 a, Vec2 b, double headway_s) {
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    for (double t = t_lap0 - len / 8.0; t < t_lap1; t += U(rng, 0.5, 1.5) * headway_s) {
      const double speed = U(rng, 7.0, 12.0);
      const Vec2 v{(b.x - a.x) / len * speed, (b.y - a.y) / len * speed};
      add_vehicle(a, v, t, true);
      out.back().t_begin = std::max(t_lap0, t);
      out.back().t_end = std::min(t_lap1, t + len / speed);
    }
  };
  stream({kLane, 250}, {kLane, -150}, 7.0);      // B southbound
  stream({-kLane, -150}, {-kLane, 250}, 9.0);    // B northbound (ego's lane after the turn)
  stream({0, -kLane}, {-250, -kLane}, 14.0);     // A westbound (oncoming)
  stream({-250, 200 + kLane}, {0, 200 + kLane}, 16.0);  // C eastbound (oncoming)
  stream({-250 - kLane, 0}, {-250 - kLane, 200}, 16.0); // D northbound (oncoming)
  // Remove moving vehicles that would sit in the junction box while the ego waits there.
  // Pedestrians on sidewalks away from the site, every lap.
  auto add_ped = [&](Vec2 p, Vec2 v, double t0, double t_begin, double t_end) {
    out.push_back({next++, ObjectClass::kPedestrian, Bern(rng, 0.8) ? "pedestrian" : "person", 0.5,
                   0.5, p, v, t0, t_begin, t_end, std::hypot(v.x, v.y) > 0});
  };
  for (int i = 0; i < 6; ++i) {
    Vec2 p;
    do {
      const int st = static_cast<int>(U(rng, 0, 4));
      const double u = U(rng, 0.05, 0.95);
      const double side = Bern(rng, 0.5) ? kSidewalk : -kSidewalk;
      const Street& s = streets[st];
      const double len = std::hypot(s.b.x - s.a.x, s.b.y - s.a.y);
      const Vec2 dir{(s.b.x - s.a.x) / len, (s.b.y - s.a.y) / len};
      p = {s.a.x + dir.x * u * len - dir.y * side, s.a.y + dir.y * u * len + dir.x * side};
    } while (NearJunction(p, 70));
    add_ped(p, {0, 0}, t_lap0, t_lap0, t_lap1);
  }
  if (plan.scenario_ii) {
    // Walkers on B's sidewalks near the junction, and crossings timed to the ego's arrival.
    const int walkers = static_cast<int>(U(rng, 3, 9));
    for (int i = 0; i < walkers; ++i) {
      const double side = Bern(rng, 0.5) ? kSidewalk : -kSidewalk;
      const double speed = U(rng, 1.0, 1.6) * (Bern(rng, 0.5) ? 1 : -1);
      const double y_at_junction = U(rng, -25, 45);
      add_ped({side, y_at_junction}, {0, speed}, t_junction + U(rng, -6, 6), t_lap0, t_lap1);
    }
    const int crossers = static_cast<int>(U(rng, 1, 4));
    for (int i = 0; i < crossers; ++i) {
      const double speed = U(rng, 1.1, 1.5);
      const double tc = t_junction + U(rng, -8, 8);
      if (Bern(rng, 0.5)) {
        // Across B just north of the junction: the ego's path after the turn.
        const double y = U(rng, 12, 22);
        add_ped({kSidewalk, y}, {-speed, 0}, tc, tc, tc + 2 * kSidewalk / speed);
      } else {
        // Across A just before the junction.
        const double x = U(rng, -22, -12);
        add_ped({x, -kSidewalk}, {0, speed}, tc, tc, tc + 2 * kSidewalk / speed);
      }
    }
    // Standing pedestrians waiting at the corners.
    const int standing = static_cast<int>(U(rng, 1, 4));
    for (int i = 0; i < standing; ++i) {
      add_ped({U(rng, -30, -10), Bern(rng, 0.5) ? kSidewalk : -kSidewalk}, {0, 0}, t_lap0, t_lap0,
              t_lap1);
    }
  }
  return out;
}

// --- The driver's head ----------------------------------------------------------------------
struct Fixation {
  enum Kind { kRoad, kObject, kAway, kScan, kPhone } kind = kRoad;
  double until = 0;
  double yaw_offset = 0;  // for kRoad/kAway/kScan (rad)
  size_t agent = 0;       // for kObject
};

// Bearing of the road ahead (lookahead point on the route) from the eye, vehicle frame.
double RoadAheadYaw(const Route& route, const EgoState& e, Vec2 eye) {
  const PathPoint p = route.At(e.s + 14.0);
  const Vec2 v = VehicleFromMap({.x_m = e.x, .y_m = e.y, .heading_rad = e.heading}, {p.x, p.y});
  return std::atan2(v.y - eye.y, v.x - eye.x);
}

Vec2 ToVehicle(const EgoState& e, Vec2 p) {
  return VehicleFromMap({.x_m = e.x, .y_m = e.y, .heading_rad = e.heading}, p);
}

}  // namespace

const char* BehaviourName(Behaviour b) {
  switch (b) {
    case Behaviour::kAttentive:
      return "attentive";
    case Behaviour::kLookAway:
      return "look_away";
    case Behaviour::kDaydream:
      return "daydream";
    case Behaviour::kPhone:
      return "phone";
    case Behaviour::kOneSide:
      return "one_side";
  }
  return "attentive";
}

std::vector<DriverPlan> PaperStudyPlan(uint64_t seed, bool hard) {
  // Table II of the paper; G's laps 4-7 ("Low/Regular") as low, regular, low, low so that
  // 10 of the 25 laps are low, as the paper reports.
  const std::vector<std::pair<std::string, std::string>> table = {
      {"A", "RLL"}, {"B", "RLR"}, {"C", "RRL"}, {"D", "RLR"},
      {"E", "RRR"}, {"F", "RRR"}, {"G", "RLLLRLL"}};
  std::vector<DriverPlan> plan;
  std::vector<LapPlan*> all;
  for (const auto& [d, laps] : table) {
    DriverPlan p;
    p.driver = d;
    for (size_t i = 0; i < laps.size(); ++i) {
      p.laps.push_back({static_cast<int>(i + 1), laps[i] == 'R', false});
    }
    plan.push_back(std::move(p));
  }
  for (auto& p : plan) {
    for (auto& l : p.laps) all.push_back(&l);
  }
  Rng rng(seed * 7919 + 17);
  std::shuffle(all.begin(), all.end(), rng);
  for (size_t i = 0; i < 10 && i < all.size(); ++i) all[i]->scenario_ii = true;
  Rng brng(seed * 31337 + 5);
  const Behaviour hard_kinds[] = {Behaviour::kLookAway, Behaviour::kDaydream, Behaviour::kPhone,
                                  Behaviour::kOneSide};
  size_t k = static_cast<size_t>(brng() % 4);
  for (auto& p : plan) {
    for (auto& l : p.laps) {
      if (l.regular) continue;
      l.behaviour = hard ? hard_kinds[k++ % 4] : Behaviour::kLookAway;
    }
  }
  return plan;
}

std::vector<DriverPlan> LongDrivePlan(double hours, uint64_t seed) {
  Rng rng(seed * 104729 + 3);
  DriverPlan p;
  p.driver = "L";
  // A lap takes about 140 s on the simulated route; plan for laps as short as 100 s.
  const int laps = std::max(1, static_cast<int>(std::ceil(hours * 3600.0 / 100.0)));
  for (int i = 0; i < laps; ++i) {
    const bool regular = !Bern(rng, 0.4);
    const bool scenario_ii = Bern(rng, 0.4);
    p.laps.push_back({i + 1, regular, scenario_ii,
                      regular ? Behaviour::kAttentive : Behaviour::kLookAway});
  }
  return {p};
}

Site JunctionSite() {
  Site s;
  s.name = "junction";
  s.rings.push_back(Polygon{{{-40, -25}, {20, -25}, {20, 40}, {-40, 40}}});
  s.bounds = BoundingBox(s.rings[0]);
  return s;
}

std::string StudyOptions::Validate() const {
  if (!(head_rate_hz > 0 && perception_rate_hz > 0 && ego_rate_hz > 0)) return "rates must be > 0";
  if (!(p_detect_vehicle >= 0 && p_detect_vehicle <= 1 && p_detect_pedestrian >= 0 &&
        p_detect_pedestrian <= 1)) {
    return "detection probabilities must be in [0, 1]";
  }
  if (!(position_noise_m >= 0 && head_noise_deg >= 0)) return "noise must be >= 0";
  return {};
}

namespace {

struct LapOutput {
  std::vector<EgoState> ego;
  std::vector<HeadSample> head;
  std::vector<std::pair<Detection, const char*>> objects;
};

LapOutput SimulateLap(const StudyOptions& o, const LapPlan& plan, double t0, int64_t id_base,
                      Vec2 eye, Rng& rng) {
  const Route& route = TheRoute();
  LapOutput out;
  const double dt = 0.01;
  out.ego = SimulateEgo(route, t0, dt, rng);
  const double t1 = out.ego.back().t + dt;
  double t_junction = t0;
  for (const auto& e : out.ego) {
    if (e.s >= route.junction_s()) {
      t_junction = e.t;
      break;
    }
  }
  const std::vector<Agent> agents = MakeAgents(plan, t0, t1, t_junction, id_base, rng);
  auto ego_at = [&](double t) -> const EgoState& {
    const size_t i = std::min(out.ego.size() - 1, static_cast<size_t>(std::max(0.0, (t - t0) / dt)));
    return out.ego[i];
  };
  // Perception at perception_rate_hz.
  const double half_fov = DegToRad(o.sensor_half_fov_deg);
  for (double t = t0; t < t1; t += 1.0 / o.perception_rate_hz) {
    const EgoState& e = ego_at(t);
    for (const Agent& a : agents) {
      if (t < a.t_begin || t > a.t_end) continue;
      const Vec2 p = ToVehicle(e, a.At(t));
      if (p.x <= 0.5 || std::hypot(p.x, p.y) > o.sensor_range_m) continue;
      if (std::abs(std::atan2(p.y, p.x)) > half_fov) continue;
      const double pd = a.cls == ObjectClass::kVehicle ? o.p_detect_vehicle : o.p_detect_pedestrian;
      if (!Bern(rng, pd)) continue;
      Detection d;
      d.t = t;
      d.cls = a.cls;
      d.id = a.id;
      d.x_m = p.x + N(rng, o.position_noise_m);
      d.y_m = p.y + N(rng, o.position_noise_m);
      d.width_m = a.width;
      d.length_m = a.length;
      out.objects.emplace_back(d, a.name);
    }
    for (int k = Poisson(rng, o.false_detections_per_scan); k > 0; --k) {
      Detection d;
      d.t = t;
      const bool ped = Bern(rng, 0.3);
      d.cls = ped ? ObjectClass::kPedestrian : ObjectClass::kVehicle;
      d.x_m = U(rng, 2, 30);
      d.y_m = U(rng, -15, 15);
      d.width_m = ped ? 0.5 : 1.8;
      d.length_m = ped ? 0.5 : 4.5;
      out.objects.emplace_back(d, ped ? "pedestrian" : "car");
    }
    for (int k = Poisson(rng, o.unknown_class_per_scan); k > 0; --k) {
      Detection d;
      d.t = t;
      d.x_m = U(rng, 2, 30);
      d.y_m = U(rng, -15, 15);
      d.width_m = 0.4;
      d.length_m = 0.4;
      out.objects.emplace_back(d, "traffic_sign");
    }
  }
  // The driver's head at head_rate_hz: fixations with dwell times.
  // Fixation mix of the lap's behaviour.
  struct HeadModel {
    double p_object, p_away, p_scan, p_phone;
    double object_median_s, road_sd_deg, road_min_s, road_max_s;
  };
  HeadModel hm{0.55, 0.05, 0.15, 0.0, 0.8, 3.0, 0.4, 1.5};
  switch (plan.behaviour) {
    case Behaviour::kAttentive:
      break;
    case Behaviour::kLookAway:
      hm = {0.10, 0.25, 0.03, 0.0, 0.4, 1.5, 1.0, 4.0};
      break;
    case Behaviour::kDaydream:
      hm = {0.03, 0.02, 0.0, 0.0, 0.4, 1.0, 2.0, 6.0};
      break;
    case Behaviour::kPhone:
      hm = {0.08, 0.0, 0.02, 0.35, 0.4, 1.5, 1.0, 3.0};
      break;
    case Behaviour::kOneSide:
      hm = {0.55, 0.02, 0.15, 0.0, 0.8, 3.0, 0.4, 1.5};
      break;
  }
  // One-side checkers look at one side only (left: +1, right: -1).
  const double side = plan.behaviour == Behaviour::kOneSide ? (Bern(rng, 0.5) ? 1.0 : -1.0) : 0.0;
  const double p_object = hm.p_object, p_away = hm.p_away, p_scan = hm.p_scan;
  Fixation fix;
  double check_side = 1.0;  // side of the last junction check
  double yaw = 0.0, yaw_from = 0.0, saccade_t0 = -1.0;
  HeadMeterOptions mo;
  mo.gap_rate_per_s = o.head_gap_rate_per_s;
  mo.dropout_beyond_deg = o.head_dropout_beyond_deg;
  mo.noise_deg = o.head_noise_deg;
  mo.outlier_rate = o.head_outlier_rate;
  mo.low_confidence_rate = o.head_low_confidence_rate;
  HeadMeter meter(mo);
  const double hdt = 1.0 / o.head_rate_hz;
  auto target_yaw = [&](const Fixation& f, const EgoState& e, double t) {
    switch (f.kind) {
      case Fixation::kObject: {
        const Vec2 p = ToVehicle(e, agents[f.agent].At(t));
        return std::atan2(p.y - eye.y, p.x - eye.x);
      }
      case Fixation::kAway:
      case Fixation::kScan:
      case Fixation::kPhone:
        return f.yaw_offset;
      case Fixation::kRoad:
        break;
    }
    return RoadAheadYaw(route, e, eye) + f.yaw_offset;
  };
  for (double t = t0; t < t1; t += hdt) {
    const EgoState& e = ego_at(t);
    if (t >= fix.until) {
      // Choose the next fixation.
      Fixation next;
      bool chosen = false;
      // Attentive drivers check both ways along the busy street while they approach and wait
      // at the give-way line (one-side checkers only their side).
      const bool junction_checks =
          plan.behaviour == Behaviour::kAttentive || plan.behaviour == Behaviour::kOneSide;
      if (junction_checks && e.s > route.junction_s() - 35.0 && e.s < route.junction_s() + 3.0 &&
          Bern(rng, 0.35)) {
        check_side = side != 0.0 ? side : -check_side;
        next.kind = Fixation::kScan;
        next.yaw_offset = DegToRad(U(rng, 45, 58)) * check_side;
        next.until = t + U(rng, 0.4, 0.9);
        chosen = true;
      }
      const double u = chosen ? 2.0 : U(rng, 0, 1);
      if (u < p_object) {
        // A road user in view, weighted by relevance.
        std::vector<double> w(agents.size(), 0.0);
        double total = 0.0;
        for (size_t i = 0; i < agents.size(); ++i) {
          const Agent& a = agents[i];
          if (t < a.t_begin || t > a.t_end) continue;
          const Vec2 p = ToVehicle(e, a.At(t));
          const double d = std::hypot(p.x, p.y);
          if (p.x < 1.0 || d > 30.0 || std::abs(std::atan2(p.y, p.x)) > DegToRad(50)) continue;
          if (side != 0.0 && p.y * side < 0.5) continue;  // the ignored side
          double wi = 1.0 / (d + 4.0);
          if (a.cls == ObjectClass::kPedestrian) wi *= 3.0;
          if (a.moving) wi *= 2.0;
          w[i] = wi;
          total += wi;
        }
        if (total > 0) {
          double r = U(rng, 0, total);
          for (size_t i = 0; i < agents.size(); ++i) {
            r -= w[i];
            if (r <= 0 && w[i] > 0) {
              next.kind = Fixation::kObject;
              next.agent = i;
              chosen = true;
              break;
            }
          }
          const double median = hm.object_median_s;
          next.until = t + std::clamp(median * std::exp(N(rng, 0.45)), 0.2, 3.0);
        }
      } else if (u < p_object + p_away) {
        next.kind = Fixation::kAway;
        next.yaw_offset = DegToRad(U(rng, 30, 75)) * (Bern(rng, 0.5) ? 1 : -1);
        next.until = t + U(rng, 0.8, 3.0);
        chosen = true;
      } else if (u < p_object + p_away + p_scan) {
        next.kind = Fixation::kScan;
        next.yaw_offset = DegToRad(U(rng, 15, 55)) * (Bern(rng, 0.5) ? 1 : -1);
        if (side != 0.0) next.yaw_offset = std::abs(next.yaw_offset) * side;
        next.until = t + U(rng, 0.3, 0.8);
        chosen = true;
      } else if (u < p_object + p_away + p_scan + hm.p_phone) {
        // Head down at a phone on the lap or the console: yaw near 0, pitch well down.
        next.kind = Fixation::kPhone;
        next.yaw_offset = DegToRad(N(rng, 3.0));
        next.until = t + U(rng, 1.5, 4.0);
        chosen = true;
      }
      if (!chosen) {
        next.kind = Fixation::kRoad;
        next.yaw_offset = DegToRad(N(rng, hm.road_sd_deg));
        next.until = t + U(rng, hm.road_min_s, hm.road_max_s);
      }
      fix = next;
      yaw_from = yaw;
      saccade_t0 = t;
    }
    // Saccade toward the target over 0.12 s, then pursuit of it; a road user that passes out
    // of the forward view is let go at the next sample.
    const double goal = target_yaw(fix, e, t);
    if (fix.kind == Fixation::kObject && std::abs(goal) > DegToRad(55)) fix.until = t;
    const double u = std::clamp((t - saccade_t0) / 0.12, 0.0, 1.0);
    yaw = WrapRad(yaw_from + u * AngleDiffRad(goal, yaw_from));
    // Measurement of the head pose (camera gaps: no rows).
    const auto h = meter.Measure(t, RadToDeg(yaw), fix.kind == Fixation::kPhone ? -38.0 : -5.0,
                                 hdt, rng);
    if (h) out.head.push_back(*h);
  }
  return out;
}

}  // namespace

std::string HeadMeterOptions::Validate() const {
  if (!(gap_rate_per_s >= 0 && gap_min_s >= 0 && gap_max_s > gap_min_s)) {
    return "head gaps: rate >= 0 and 0 <= gap_min_s < gap_max_s";
  }
  if (!(noise_deg > 0 && pitch_sd_deg > 0 && outlier_max_deg > outlier_min_deg)) {
    return "head noise: noise_deg, pitch_sd_deg > 0 and outlier_min_deg < outlier_max_deg";
  }
  if (!(outlier_rate >= 0 && outlier_rate <= 1 && low_confidence_rate >= 0 &&
        low_confidence_rate <= 1)) {
    return "head outlier and low-confidence rates must be in [0, 1]";
  }
  return {};
}

std::optional<HeadSample> HeadMeter::Measure(double t, double true_yaw_deg, double pitch_deg,
                                             double dt, std::mt19937_64& rng) {
  if (in_gap_ && t >= gap_until_) in_gap_ = false;
  if (!in_gap_ && Bern(rng, o_.gap_rate_per_s * dt)) {
    in_gap_ = true;
    gap_until_ = t + U(rng, o_.gap_min_s, o_.gap_max_s);
  }
  if (in_gap_) return std::nullopt;  // camera frames lost: no rows
  HeadSample h;
  h.t = t;
  if (std::abs(true_yaw_deg) > o_.dropout_beyond_deg) {
    h.confidence = 0.0;  // no face found: empty yaw
    return h;
  }
  h.yaw_deg = true_yaw_deg + N(rng, o_.noise_deg);
  if (o_.has_pitch) {
    h.pitch_deg = pitch_deg + N(rng, o_.pitch_sd_deg);
    h.roll_deg = N(rng, 2.0);
  }
  h.confidence = U(rng, 0.7, 1.0);
  if (Bern(rng, o_.outlier_rate)) {
    h.yaw_deg += U(rng, o_.outlier_min_deg, o_.outlier_max_deg) * (Bern(rng, 0.5) ? 1 : -1);
  } else if (Bern(rng, o_.low_confidence_rate)) {
    h.yaw_deg += N(rng, 10.0);
    h.confidence = U(rng, 0.1, 0.45);
  }
  return h;
}

Result<StudySummary> WriteStudy(const std::string& out_dir, const StudyOptions& options,
                                const Progress& progress) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("simulate: " + e);
  }
  const std::vector<DriverPlan> plan =
      options.drivers.empty() ? PaperStudyPlan(options.seed, options.hard) : options.drivers;
  size_t laps_total = 0;
  for (const auto& d : plan) laps_total += d.laps.size();
  StudySummary summary;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return IoError(fmt::format("{}: cannot create folder ({})", out_dir, ec.message()));
  std::string truth = "driver,lap,attention,scenario,behaviour\n";
  const Vec2 eye{1.2, -0.35};  // right-hand drive: the driver sits right of the centre line
  size_t laps_done = 0;
  for (size_t di = 0; di < plan.size(); ++di) {
    const DriverPlan& dp = plan[di];
    const std::string dir = (fs::path(out_dir) / ("drive_" + dp.driver)).string();
    auto writer = io::DriveFolderWriter::Create(dir);
    if (!writer) return writer.status();
    DriveMeta meta;
    meta.drive = "drive_" + dp.driver;
    meta.driver = dp.driver;
    meta.eye_point_m = eye;
    double t = options.start_time_s + 86400.0 * static_cast<double>(di);
    double ego_next = t;
    const double meta_start = t;
    double last_head_t = -1e300;
    for (const LapPlan& lap : dp.laps) {
      if (options.max_drive_s > 0 && t - meta_start >= options.max_drive_s) break;
      Rng rng(options.seed * 1000003ULL + di * 1009ULL + static_cast<uint64_t>(lap.lap) * 13ULL);
      LapOutput out = SimulateLap(options, lap, t, static_cast<int64_t>(lap.lap) * 100000, eye, rng);
      const double t_end = out.ego.back().t + 0.01;
      for (const auto& e : out.ego) {
        if (e.t + 1e-9 < ego_next) continue;
        writer->Write(EgoPose{e.t, e.x, e.y, WrapRad(e.heading), e.speed});
        ++summary.ego_rows;
        ego_next = e.t + 1.0 / options.ego_rate_hz;
      }
      // Files keep 4 decimals of time: never write two head rows that round to the same time.
      for (const auto& h : out.head) {
        if (h.t < last_head_t + 1e-3) continue;
        writer->Write(h);
        last_head_t = h.t;
        ++summary.head_rows;
      }
      for (const auto& [d, name] : out.objects) writer->Write(d, name);
      summary.object_rows += out.objects.size();
      meta.laps.push_back({lap.lap, t, t_end});
      truth += fmt::format("{},{},{},{},{}\n", dp.driver, lap.lap, lap.regular ? "regular" : "low",
                           lap.scenario_ii ? "II" : "I", BehaviourName(lap.behaviour));
      summary.driven_s += t_end - t;
      t = t_end;
      ++summary.laps;
      ++laps_done;
      if (progress) progress(laps_done, laps_total);
    }
    HEED_RETURN_IF_ERROR(writer->Finish(meta));
    summary.drive_dirs.push_back(dir);
    ++summary.drives;
  }
  summary.sites_path = (fs::path(out_dir) / "sites.geojson").string();
  HEED_RETURN_IF_ERROR(io::WriteSitesGeoJson(summary.sites_path, {JunctionSite()}));
  summary.truth_path = (fs::path(out_dir) / "truth.csv").string();
  std::ofstream tf(summary.truth_path);
  tf << truth;
  if (!tf) return IoError(fmt::format("{}: write failed", summary.truth_path));
  return summary;
}

}  // namespace heed::sim
