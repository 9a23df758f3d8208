#include "heed/sim/worlds.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "heed/core/angles.h"
#include "heed/io/drive_folder_writer.h"
#include "heed/io/output_dir.h"
#include "heed/io/sites.h"

namespace heed::sim {
namespace fs = std::filesystem;
namespace {

using Rng = std::mt19937_64;

double U(Rng& r, double a, double b) { return std::uniform_real_distribution<double>(a, b)(r); }
double N(Rng& r, double sd) { return std::normal_distribution<double>(0.0, sd)(r); }
bool Bern(Rng& r, double p) { return U(r, 0.0, 1.0) < p; }
int UI(Rng& r, int a, int b) { return std::uniform_int_distribution<int>(a, b)(r); }
int Poisson(Rng& r, double mean) {
  return mean > 0 ? std::poisson_distribution<int>(mean)(r) : 0;
}

Vec2 Add(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
Vec2 Scale(Vec2 a, double k) { return {a.x * k, a.y * k}; }
Vec2 Dir(double phi) { return {std::cos(phi), std::sin(phi)}; }
Vec2 Left(Vec2 d) { return {-d.y, d.x}; }
double Dist(Vec2 a, Vec2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

// A path sampled every ~0.5 m with its arc length.
class Path {
 public:
  void Add(Vec2 p) {
    if (!pts_.empty() && Dist(pts_.back(), p) < 1e-6) return;
    s_.push_back(pts_.empty() ? 0.0 : s_.back() + Dist(pts_.back(), p));
    pts_.push_back(p);
  }
  void Line(Vec2 a, Vec2 b) {
    const int n = std::max(1, static_cast<int>(Dist(a, b) / 0.5));
    for (int i = 0; i <= n; ++i) Add(Add_(a, Scale({b.x - a.x, b.y - a.y}, double(i) / n)));
  }
  void Bezier(Vec2 a, Vec2 c, Vec2 b) {
    for (int i = 0; i <= 40; ++i) {
      const double u = i / 40.0, v = 1 - u;
      Add({v * v * a.x + 2 * u * v * c.x + u * u * b.x, v * v * a.y + 2 * u * v * c.y + u * u * b.y});
    }
  }
  void Arc(Vec2 centre, double r, double a0, double sweep) {
    const int n = std::max(4, static_cast<int>(std::abs(sweep) * r / 0.5));
    for (int i = 0; i <= n; ++i) Add(Add_(centre, Scale(Dir(a0 + sweep * i / n), r)));
  }
  double length() const { return s_.empty() ? 0.0 : s_.back(); }
  bool empty() const { return pts_.empty(); }
  Vec2 At(double s) const {
    if (pts_.size() < 2) return pts_.empty() ? Vec2{} : pts_[0];
    s = std::clamp(s, 0.0, length());
    const size_t i = std::min<size_t>(
        pts_.size() - 1, std::max<size_t>(1, std::lower_bound(s_.begin(), s_.end(), s) - s_.begin()));
    const double u = s_[i] > s_[i - 1] ? (s - s_[i - 1]) / (s_[i] - s_[i - 1]) : 0.0;
    return {pts_[i - 1].x + u * (pts_[i].x - pts_[i - 1].x),
            pts_[i - 1].y + u * (pts_[i].y - pts_[i - 1].y)};
  }
  double HeadingAt(double s) const {
    const Vec2 a = At(s - 0.5), b = At(s + 0.5);
    return std::atan2(b.y - a.y, b.x - a.x);
  }

 private:
  static Vec2 Add_(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
  std::vector<Vec2> pts_;
  std::vector<double> s_;
};

// --- Site layout: arms leave the centre (origin) at angles; the ego enters from the west. ----
constexpr double kLaneOff = 1.8;
constexpr double kKerb = 5.5;
constexpr double kSidewalk = 8.0;
constexpr double kRing = 13.0;  // roundabout circulating radius

struct Layout {
  SiteKind site;
  double keep;  // +1 left-hand traffic, -1 right-hand
  std::vector<double> arms;  // arm angles (rad)
  double far_m;
  double stop_r;  // distance of the give-way line from the centre
  double kerb = kKerb;          // parked cars this far from the road's centre line
  double sidewalk = kSidewalk;  // pedestrians this far
};

// Lane point at distance r along arm `phi`, travelling in (toward the centre) or out; lane 0 is
// the near-side lane, lane 1 the one beside it (multi-lane roads).
Vec2 LanePoint(const Layout& L, double phi, double r, bool inbound, int lane = 0) {
  const Vec2 u = Dir(phi);
  const Vec2 d = inbound ? Scale(u, -1) : u;
  return Add(Scale(u, r), Scale(Left(d), L.keep * kLaneOff * (1 + 2 * lane)));
}

// Route from arm a (inbound) to arm b (outbound), `far_a` / `far_b` metres out.
Path Route(const Layout& L, double a, double b, double far_a, double far_b, int lane = 0) {
  Path p;
  if (L.site == SiteKind::kRoundabout) {
    const double dir = L.keep > 0 ? -1.0 : 1.0;  // LHT clockwise, RHT counter-clockwise
    const Vec2 in0 = LanePoint(L, a, far_a, true), in1 = LanePoint(L, a, kRing + 7, true);
    p.Line(in0, in1);
    const double a0 = a + dir * 0.35;
    double sweep = WrapRad((b - dir * 0.35) - a0);
    if (dir > 0 && sweep <= 0.1) sweep += 2 * kPi;
    if (dir < 0 && sweep >= -0.1) sweep -= 2 * kPi;
    const Vec2 ring0 = Scale(Dir(a0), kRing);
    p.Bezier(in1, Add(Scale(Dir(a), kRing + 2), Scale(Left(Dir(a + kPi)), L.keep * kLaneOff * 0.5)),
             ring0);
    p.Arc({0, 0}, kRing, a0, sweep);
    const Vec2 out1 = LanePoint(L, b, kRing + 7, false);
    p.Bezier(Scale(Dir(a0 + sweep), kRing), Scale(Dir(b), kRing + 2), out1);
    p.Line(out1, LanePoint(L, b, far_b, false));
    return p;
  }
  const double r0 = L.stop_r;
  const Vec2 in0 = LanePoint(L, a, far_a, true, lane), in1 = LanePoint(L, a, r0, true, lane);
  const Vec2 out1 = LanePoint(L, b, r0, false, lane), out0 = LanePoint(L, b, far_b, false, lane);
  p.Line(in0, in1);
  // Control point: where the inbound and outbound lane lines meet (midpoint when parallel).
  const Vec2 da = Dir(a + kPi), db = Dir(b);
  const double den = da.x * db.y - da.y * db.x;
  Vec2 c{(in1.x + out1.x) / 2, (in1.y + out1.y) / 2};
  if (std::abs(den) > 1e-6) {
    const double t = ((out1.x - in1.x) * db.y - (out1.y - in1.y) * db.x) / den;
    c = Add(in1, Scale(da, t));
  }
  p.Bezier(in1, c, out1);
  p.Line(out1, out0);
  return p;
}

// --- Ego along its path ----------------------------------------------------------------------
struct EgoState {
  double t, s, x, y, heading, speed;
};

std::vector<EgoState> DriveEgo(const Path& path, double t0, double dt, double v_max,
                               double stop_s, double wait_s) {
  // Speed limit from curvature (lateral acceleration 2 m/s^2).
  const double len = path.length();
  const int n = static_cast<int>(len) + 1;
  std::vector<double> vlim(static_cast<size_t>(n) + 1, v_max);
  for (int i = 0; i <= n; ++i) {
    const double k = std::abs(AngleDiffRad(path.HeadingAt(i + 2.0), path.HeadingAt(i - 2.0))) / 4.0;
    if (k > 1e-4) vlim[static_cast<size_t>(i)] = std::min(v_max, std::max(2.5, std::sqrt(2.0 / k)));
  }
  std::vector<EgoState> out;
  double t = t0, s = 0.0, v = v_max * 0.8, wait_until = -1.0;
  bool stopped = stop_s < 0;
  while (s < len) {
    double target = v_max;
    for (int k = 0; k < 40 && s + k < len; ++k) {
      const double vl = vlim[static_cast<size_t>(std::min(n, static_cast<int>(s) + k))];
      target = std::min(target, std::sqrt(vl * vl + 2.0 * 1.8 * k));
    }
    if (!stopped) {
      const double d = stop_s - s;
      if (d > 0) target = std::min(target, std::sqrt(2.0 * 1.5 * d));
      if (d <= 0.05) {
        stopped = true;
        wait_until = t + wait_s;
      }
    }
    const bool waiting = stopped && t < wait_until;
    const double a = std::clamp((target - v) / dt, -3.5, 1.5);
    v = waiting ? 0.0 : std::max(0.0, v + a * dt);
    if (!stopped && s + v * dt > stop_s) v = std::max(0.0, (stop_s - s) / dt);
    const Vec2 p = path.At(s);
    out.push_back({t, s, p.x, p.y, path.HeadingAt(s), v});
    s += v * dt;
    t += dt;
  }
  return out;
}

Vec2 ToVehicle(const EgoState& e, Vec2 p) {
  return VehicleFromMap({.x_m = e.x, .y_m = e.y, .heading_rad = e.heading}, p);
}

// --- Road users ----------------------------------------------------------------------------
struct Agent {
  int64_t id;
  ObjectClass cls;
  const char* name;
  double width, length;
  Path path;        // followed at `speed` from t_start; static agents: one point
  double t_start, speed;
  double t_begin, t_end;
  bool moving, lead = false;
  const std::vector<EgoState>* ego = nullptr;  // lead: ahead of the ego on its path
  const Path* ego_path = nullptr;
  Vec2 At(double t) const {
    if (lead) {
      const EgoState& e = (*ego)[std::min(ego->size() - 1, static_cast<size_t>(std::max(
                                                             0.0, (t - ego->front().t) / 0.01)))];
      return ego_path->At(e.s + 8.0 + 1.8 * e.speed);
    }
    return path.At(speed * (t - t_start));
  }
};

struct Driver {
  double p_user, p_check, side_bias, ped_pref, move_pref, dist_k;
  double user_dwell_s, ahead_min_s, ahead_max_s, ahead_sd_deg, look_ahead_m;
  double saccade_s;
};

// Where a driver's mirrors and instruments are, deg of yaw (left positive) and pitch, for a car
// driven on the `keep` side (1: left-hand traffic, the driver sits on the right).
struct Mirrors {
  double interior, near_side, far_side, instrument_pitch;
};
Mirrors DrawMirrors(Rng& r, double keep) {
  return {keep * U(r, 18, 32), keep * U(r, 45, 60), -keep * U(r, 30, 42), U(r, -22, -14)};
}

Driver DrawDriver(Rng& r) {
  Driver d;
  d.p_user = U(r, 0.35, 0.65);
  d.p_check = U(r, 0.04, 0.15);
  // Often more on one side than the other.
  d.side_bias = Bern(r, 0.5) ? U(r, 0.35, 0.65) : (Bern(r, 0.5) ? U(r, 0.12, 0.3) : U(r, 0.7, 0.88));
  d.ped_pref = U(r, 1.0, 4.0);
  d.move_pref = U(r, 1.0, 3.0);
  d.dist_k = U(r, 0.3, 1.8);
  d.user_dwell_s = U(r, 0.4, 1.2);
  d.ahead_min_s = U(r, 0.3, 0.8);
  d.ahead_max_s = d.ahead_min_s + U(r, 0.6, 1.8);
  d.ahead_sd_deg = U(r, 1.5, 4.0);
  d.look_ahead_m = U(r, 10, 20);
  d.saccade_s = U(r, 0.08, 0.18);
  return d;
}

struct LapOut {
  std::vector<EgoState> ego;
  std::vector<HeadSample> head;
  std::vector<std::pair<Detection, const char*>> objects;
  bool pedestrians_at_site = false;
};

const char* VehicleName(Rng& r) {
  const double u = U(r, 0, 1);
  return u < 0.75 ? "car" : (u < 0.85 ? "van" : (u < 0.95 ? "truck" : "bus"));
}

LapOut SimulateWorldLap(const WorldParams& w, const Driver& drv, LowMode mode, double t0,
                        int64_t id_base, Vec2 eye, Rng& rng) {
  Layout L;
  L.site = w.site;
  L.keep = w.keep_left ? 1.0 : -1.0;
  L.far_m = std::max(w.approach_m, w.exit_m) + 20;
  L.stop_r = 9.0;
  const double W = kPi, E = 0.0, Nn = kPi / 2, S = -kPi / 2;
  switch (w.site) {
    case SiteKind::kTJunction: L.arms = {W, Nn, S}; break;
    case SiteKind::kCrossroads: L.arms = {W, E, Nn, S}; break;
    case SiteKind::kRoundabout: L.arms = {W, E, Nn, S}; break;
    case SiteKind::kCrossing: L.arms = {W, E}; L.stop_r = 6.0; break;
    case SiteKind::kArterial:
      // Two lanes each way; a slip road joins from the near side at the centre, where a
      // signalised pedestrian crossing also is.
      L.arms = {W, E, kPi - L.keep * 0.3};
      L.stop_r = 6.0;
      L.kerb = kKerb + 2 * kLaneOff;
      L.sidewalk = kSidewalk + 2 * kLaneOff;
      break;
  }
  // The ego's manoeuvre this lap.
  double exit_arm = E;
  if (w.site == SiteKind::kTJunction) exit_arm = Bern(rng, 0.5) ? Nn : S;
  if (w.site == SiteKind::kCrossroads || w.site == SiteKind::kRoundabout) {
    const double ex[] = {E, Nn, S};
    exit_arm = ex[UI(rng, 0, 2)];
  }
  const Path ego_path = Route(L, W, exit_arm, w.approach_m, w.exit_m);
  const double crossing_s = [&] {
    double best = 0, bd = 1e9;
    for (double s = 0; s < ego_path.length(); s += 0.5) {
      const double d = std::hypot(ego_path.At(s).x, ego_path.At(s).y);
      if (d < bd) {
        bd = d;
        best = s;
      }
    }
    return best;
  }();
  const int crossers = UI(rng, 0, w.crossers_max);
  bool stops = true;
  if (w.site == SiteKind::kCrossing || w.site == SiteKind::kArterial) {
    stops = crossers > 0 || Bern(rng, 0.3);  // the crossing's signal is red
  }
  if (w.site == SiteKind::kRoundabout) stops = Bern(rng, 0.6);
  const double stop_s = stops ? std::max(5.0, w.approach_m - (w.site == SiteKind::kRoundabout
                                                                  ? kRing + 7
                                                                  : L.stop_r))
                              : -1.0;
  LapOut out;
  const double dt = 0.01;
  out.ego = DriveEgo(ego_path, t0, dt, w.v_max_mps * U(rng, 0.9, 1.1), stop_s,
                     U(rng, 0.5, w.wait_max_s));
  const double t1 = out.ego.back().t + dt;
  double t_site = t0;
  for (const auto& e : out.ego) {
    if (e.s >= crossing_s) {
      t_site = e.t;
      break;
    }
  }
  auto ego_at = [&](double t) -> const EgoState& {
    return out.ego[std::min(out.ego.size() - 1, static_cast<size_t>(std::max(0.0, (t - t0) / dt)))];
  };

  // Road users.
  std::vector<Agent> agents;
  int64_t next = id_base;
  auto add_static = [&](ObjectClass c, const char* name, double wd, double ln, Vec2 p) {
    Agent a{next++, c, name, wd, ln, {}, t0, 0.0, t0, t1, false};
    a.path.Add(p);
    agents.push_back(std::move(a));
  };
  auto add_mover = [&](ObjectClass c, const char* name, double wd, double ln, Path p, double ts,
                       double v) {
    const double te = ts + p.length() / v;
    if (te < t0 || ts > t1) return;
    agents.push_back({next++, c, name, wd, ln, std::move(p), ts, v, std::max(t0, ts),
                      std::min(t1, te), true});
  };
  const double arm_len = L.far_m;
  const double r_min = w.site == SiteKind::kRoundabout ? kRing + 9 : 12.0;
  // Parked cars on both kerbs of every arm.
  for (double phi : L.arms) {
    for (double side : {-1.0, 1.0}) {
      for (double r = r_min + U(rng, 0, 4); r < arm_len; r += U(rng, 5.8, 7.5)) {
        if (!Bern(rng, w.parked_density)) continue;
        const Vec2 p = Add(Scale(Dir(phi), r), Scale(Left(Dir(phi)), side * L.kerb));
        const char* n = VehicleName(rng);
        const bool big = std::string_view(n) == "truck" || std::string_view(n) == "bus";
        add_static(ObjectClass::kVehicle, n, big ? 2.5 : 1.8, big ? 8.5 : U(rng, 4.2, 5.0), p);
      }
    }
  }
  // Moving traffic between arms (not in the ego's own lane: that is the lead vehicle).
  if (w.site == SiteKind::kArterial) {
    // Oncoming traffic in both lanes, vehicles merging from the slip road into the ego's
    // direction, and vehicles overtaking the ego in the lane beside it.
    struct Stream {
      double a, b;
      int lane;
      double headway_k, v0, v1;
    };
    const Stream streams[] = {{E, W, 0, 1.0, 11, 16}, {E, W, 1, 1.5, 12, 17},
                              {L.arms[2], E, 0, 1.2, 9, 14}, {W, E, 1, 1.5, 13, 18}};
    for (const Stream& st : streams) {
      const double hw = w.traffic_headway_s * st.headway_k;
      for (double ts = t0 - 15.0 + U(rng, 0, hw); ts < t1; ts += hw * U(rng, 0.5, 1.5)) {
        const char* n = VehicleName(rng);
        const bool big = std::string_view(n) == "truck" || std::string_view(n) == "bus";
        add_mover(ObjectClass::kVehicle, n, big ? 2.5 : 1.8, big ? 8.5 : 4.6,
                  Route(L, st.a, st.b, arm_len, arm_len, st.lane), ts, U(rng, st.v0, st.v1));
      }
    }
  }
  for (double a : L.arms) {
    if (w.site == SiteKind::kArterial) break;
    for (double b : L.arms) {
      if (a == b) continue;
      if (a == W) continue;  // traffic from behind the ego
      const bool straight = std::abs(WrapRad(a - b + kPi)) < 0.1;
      const double hw = w.traffic_headway_s * (straight ? 1.0 : 2.5);
      for (double ts = t0 - 15.0 + U(rng, 0, hw); ts < t1; ts += hw * U(rng, 0.5, 1.5)) {
        const double v = w.site == SiteKind::kRoundabout ? U(rng, 5, 8) : U(rng, 6, 12);
        const char* n = VehicleName(rng);
        const bool big = std::string_view(n) == "truck" || std::string_view(n) == "bus";
        add_mover(ObjectClass::kVehicle, n, big ? 2.5 : 1.8, big ? 8.5 : 4.6,
                  Route(L, a, b, arm_len, arm_len), ts, v);
      }
    }
  }
  // Cyclists along the ego's road or across it.
  for (int i = UI(rng, 0, w.cyclists_max); i > 0; --i) {
    const double a = L.arms[static_cast<size_t>(UI(rng, 1, static_cast<int>(L.arms.size()) - 1))];
    Path p = Route(L, a, W, arm_len, arm_len);
    add_mover(ObjectClass::kCyclist, Bern(rng, 0.5) ? "cyclist" : "bicycle", 0.6, 1.8, std::move(p),
              t_site - U(rng, 5, 15), U(rng, 3, 6));
  }
  // Lead vehicle in the ego's lane.
  if (Bern(rng, w.p_lead)) {
    Agent a{next++, ObjectClass::kVehicle, "car", 1.8, 4.5, {}, t0, 0, t0, t1, true};
    a.lead = true;
    a.ego = &out.ego;
    a.ego_path = &ego_path;
    // The lead drives off ahead once the ego is through the site.
    a.t_end = std::min(t1, t_site + U(rng, 2, 8));
    agents.push_back(std::move(a));
  }
  // Pedestrians on the sidewalks.
  for (int i = 0; i < w.pedestrians; ++i) {
    const double phi = L.arms[static_cast<size_t>(UI(rng, 0, static_cast<int>(L.arms.size()) - 1))];
    const double side = Bern(rng, 0.5) ? 1.0 : -1.0;
    const double r = U(rng, r_min - 4, 70);
    const Vec2 p = Add(Scale(Dir(phi), r), Scale(Left(Dir(phi)), side * L.sidewalk));
    if (Bern(rng, 0.5)) {
      add_static(ObjectClass::kPedestrian, Bern(rng, 0.8) ? "pedestrian" : "person", 0.5, 0.5, p);
    } else {
      Path pp;
      const double dirs = Bern(rng, 0.5) ? 1.0 : -1.0;
      pp.Line(p, Add(p, Scale(Dir(phi), dirs * 60.0)));
      const double v = U(rng, 0.9, 1.6);
      add_mover(ObjectClass::kPedestrian, "pedestrian", 0.5, 0.5, std::move(pp),
                t_site - U(rng, 0, 40), v);
    }
    if (r < 40) out.pedestrians_at_site = true;
  }
  // Crossers, timed around the ego's arrival at the site.
  for (int i = 0; i < crossers; ++i) {
    double phi = L.arms[static_cast<size_t>(UI(rng, 0, static_cast<int>(L.arms.size()) - 1))];
    double r = U(rng, L.stop_r - 2, L.stop_r + 6);
    if (w.site == SiteKind::kCrossing || w.site == SiteKind::kArterial) {
      phi = E;
      r = U(rng, 0.0, 2.0);
    }
    const double side = Bern(rng, 0.5) ? 1.0 : -1.0;
    Path pp;
    pp.Line(Add(Scale(Dir(phi), r), Scale(Left(Dir(phi)), side * L.sidewalk)),
            Add(Scale(Dir(phi), r), Scale(Left(Dir(phi)), -side * L.sidewalk)));
    const double v = U(rng, 1.0, 1.6);
    add_mover(ObjectClass::kPedestrian, "pedestrian", 0.5, 0.5, std::move(pp),
              t_site - U(rng, -2, 10), v);
    out.pedestrians_at_site = true;
  }

  // Perception.
  const double half_fov = DegToRad(w.sensor_half_fov_deg);
  std::vector<int> id_gen(agents.size(), 0);
  struct Ghost {
    int64_t id;
    Vec2 p;
    double until;
    bool ped;
  };
  std::vector<Ghost> ghosts;
  int64_t ghost_id = id_base + 50000;
  const double pdt = 1.0 / w.perception_hz;
  for (double t = t0; t < t1; t += pdt) {
    const EgoState& e = ego_at(t);
    for (size_t i = 0; i < agents.size(); ++i) {
      const Agent& a = agents[i];
      if (t < a.t_begin || t > a.t_end) continue;
      const Vec2 p = ToVehicle(e, a.At(t));
      if (p.x <= 0.5 || std::hypot(p.x, p.y) > w.sensor_range_m) continue;
      if (std::abs(std::atan2(p.y, p.x)) > half_fov) continue;
      if (Bern(rng, w.id_switch_per_s * pdt)) ++id_gen[i];
      if (!Bern(rng, w.p_detect)) continue;
      Detection d;
      d.t = t;
      d.cls = a.cls;
      d.id = a.id + 1000000LL * id_gen[i];
      d.x_m = p.x + N(rng, w.position_noise_m);
      d.y_m = p.y + N(rng, w.position_noise_m);
      if (Bern(rng, w.p_sizes)) {
        d.width_m = a.width;
        d.length_m = a.length;
      }
      out.objects.emplace_back(d, a.name);
    }
    // Clutter: short ghost tracks at random places.
    for (int k = Poisson(rng, w.clutter_per_scan); k > 0; --k) {
      ghosts.push_back({ghost_id++, {U(rng, 2, 35), U(rng, -15, 15)}, t + U(rng, 0.05, 1.5),
                        Bern(rng, 0.4)});
    }
    for (const Ghost& g : ghosts) {
      if (t > g.until || !Bern(rng, 0.8)) continue;
      Detection d;
      d.t = t;
      d.cls = g.ped ? ObjectClass::kPedestrian : ObjectClass::kVehicle;
      d.id = g.id;
      d.x_m = g.p.x + N(rng, 0.3);
      d.y_m = g.p.y + N(rng, 0.3);
      out.objects.emplace_back(d, g.ped ? "pedestrian" : "car");
    }
    std::erase_if(ghosts, [t](const Ghost& g) { return g.until < t; });
  }

  // The driver's gaze (from the true eye) and head.
  enum Kind { kAhead, kUser, kCheck, kPhone, kStare, kDaydream, kInstrument };
  struct Fix {
    Kind kind = kAhead;
    size_t agent = 0;
    double yaw = 0;  // rad, for fixed directions / offset for ahead
    double until = 0;
  } fix;
  const double ignored_side = mode == LowMode::kOneSide ? (Bern(rng, 0.5) ? 1.0 : -1.0) : 0.0;
  const double late_s = U(rng, 3.0, 6.0);
  const double slow_tau = U(rng, 1.0, 2.2);
  const double phone_yaw = DegToRad(Bern(rng, 0.5) ? U(rng, -6, 6) : -L.keep * U(rng, 10, 22));
  const double phone_pitch = U(rng, -50, -32);
  const bool junction_site = w.site != SiteKind::kCrossing;
  const Mirrors mirrors = DrawMirrors(rng, L.keep);
  // A shifting driver's own fixed directions (besides the mirrors): 2-3 of them.
  std::vector<double> fixed_dirs;
  for (int k = UI(rng, 2, 3); k > 0; --k) {
    fixed_dirs.push_back(DegToRad(U(rng, 12, 45)) * (Bern(rng, 0.5) ? 1 : -1));
  }
  const double long_dwell_s = U(rng, 1.0, 2.2);
  // The head trails the gaze by head_lag_s: the gaze of each head sample is kept, and the head
  // moves toward the one head_lag_s before.
  const size_t lag_n = static_cast<size_t>(std::lround(w.head_lag_s * w.head_hz));
  struct Goal {
    double yaw;
    bool new_fix;
  };
  std::vector<Goal> goals;
  std::vector<double> first_seen(agents.size(), -1.0);
  double head = 0.0, head_from = 0.0, sacc_t0 = t0, drift = 0.0;
  double check_side = 1.0;
  HeadMeterOptions mo;
  mo.gap_rate_per_s = w.gap_rate_per_s;
  mo.gap_min_s = 0.3;
  mo.dropout_beyond_deg = w.dropout_beyond_deg;
  mo.noise_deg = w.head_noise_deg;
  mo.has_pitch = w.has_pitch;
  mo.pitch_sd_deg = 2.5;
  mo.outlier_rate = w.outlier_rate;
  mo.outlier_min_deg = 10.0;
  mo.outlier_max_deg = 40.0;
  mo.low_confidence_rate = w.low_confidence_rate;
  HeadMeter meter(mo);
  const double hdt = 1.0 / w.head_hz;
  const double stop_region0 = (stop_s > 0 ? stop_s : crossing_s - 10) - 30.0;
  const double stop_region1 = stop_region0 + 33.0;
  const bool engaged_mode =
      mode == LowMode::kEngaged || mode == LowMode::kOneSide || mode == LowMode::kSlowPursuit;
  auto ahead_yaw = [&](const EgoState& e) {
    const Vec2 p = ToVehicle(e, ego_path.At(e.s + drv.look_ahead_m));
    return std::atan2(p.y - eye.y, p.x - eye.x);
  };
  auto gaze_of = [&](const Fix& f, const EgoState& e, double t) {
    switch (f.kind) {
      case kUser: {
        const Vec2 p = ToVehicle(e, agents[f.agent].At(t));
        return std::atan2(p.y - eye.y, p.x - eye.x);
      }
      case kAhead:
        return ahead_yaw(e) + f.yaw;
      case kDaydream:
        return 0.4 * ahead_yaw(e) + f.yaw + drift;
      case kCheck:
      case kPhone:
      case kStare:
      case kInstrument:
        return f.yaw;
    }
    return 0.0;
  };
  bool new_fix = false;
  for (double t = t0; t < t1; t += hdt) {
    const EgoState& e = ego_at(t);
    drift = std::clamp(drift + N(rng, DegToRad(0.15)), DegToRad(-4), DegToRad(4));
    // Which road users could be looked at now.
    std::vector<std::pair<size_t, double>> cand;
    double cand_total = 0;
    size_t lead_idx = agents.size();
    for (size_t i = 0; i < agents.size(); ++i) {
      const Agent& a = agents[i];
      if (t < a.t_begin || t > a.t_end) continue;
      const Vec2 p = ToVehicle(e, a.At(t));
      const double d = std::hypot(p.x, p.y);
      if (p.x < 1.0 || d > 35.0 || std::abs(std::atan2(p.y, p.x)) > DegToRad(70)) continue;
      if (first_seen[i] < 0) first_seen[i] = t;
      if (a.lead) lead_idx = i;
      if (ignored_side != 0 && p.y * ignored_side > 0) continue;
      if (mode == LowMode::kLate && t - first_seen[i] < late_s && d > 8.0) continue;
      double wi = (p.y > 0 ? drv.side_bias : 1 - drv.side_bias) * 2;
      if (a.cls != ObjectClass::kVehicle) wi *= drv.ped_pref;
      if (a.moving) wi *= drv.move_pref;
      if (a.lead) wi *= 0.5;
      wi /= std::pow(d + 3.0, drv.dist_k);
      cand.emplace_back(i, wi);
      cand_total += wi;
    }
    if (t >= fix.until) {
      Fix nf;
      const double u = U(rng, 0, 1);
      double p_user = drv.p_user;
      if (!engaged_mode) p_user = mode == LowMode::kLate ? 0.5 : 0.05;
      const bool at_give_way = junction_site && e.s > stop_region0 && e.s < stop_region1;
      if (engaged_mode && at_give_way && Bern(rng, 0.3)) {
        // Checks toward where crossing traffic comes from, alternately each way.
        check_side = ignored_side != 0 ? -ignored_side : -check_side;
        nf.kind = kCheck;
        nf.yaw = DegToRad(U(rng, 45, 75)) * check_side;
        nf.until = t + U(rng, 0.4, 0.9);
      } else if (u < p_user && cand_total > 0) {
        double r = U(rng, 0, cand_total);
        nf.kind = kUser;
        nf.agent = cand.back().first;
        for (const auto& [i, wi] : cand) {
          r -= wi;
          if (r <= 0) {
            nf.agent = i;
            break;
          }
        }
        const double med = mode == LowMode::kLate
                               ? 0.45
                               : (w.long_looks_and_mirrors ? long_dwell_s : drv.user_dwell_s);
        nf.until = t + std::clamp(med * std::exp(N(rng, 0.45)), 0.2, 3.0);
      } else if (engaged_mode && w.long_looks_and_mirrors && u < p_user + 1.5 * drv.p_check) {
        // The mirrors and the instruments, where no tracked road user is.
        const int which = UI(rng, 0, 3);
        nf.kind = which == 3 ? kInstrument : kCheck;
        nf.yaw = DegToRad(which == 0   ? mirrors.interior
                          : which == 1 ? mirrors.near_side
                          : which == 2 ? mirrors.far_side
                                       : N(rng, 2.0));
        if (ignored_side != 0 && nf.yaw * ignored_side > 0) nf.yaw = DegToRad(mirrors.interior);
        nf.until = t + U(rng, 0.3, 0.9);
      } else if (engaged_mode && u < p_user + drv.p_check) {
        // Mirrors and scans: brief looks into directions with nothing in particular.
        nf.kind = kCheck;
        double y = DegToRad(U(rng, 15, 60)) * (Bern(rng, 0.5) ? 1 : -1);
        if (ignored_side != 0) y = std::abs(y) * -ignored_side;
        nf.yaw = y;
        nf.until = t + U(rng, 0.3, 0.8);
      } else {
        switch (mode) {
          case LowMode::kDaydream:
            if (lead_idx < agents.size() && Bern(rng, 0.6)) {
              nf.kind = kUser;
              nf.agent = lead_idx;
            } else {
              nf.kind = kDaydream;
              nf.yaw = DegToRad(N(rng, 2.0));
            }
            nf.until = t + U(rng, 3.0, 9.0);
            break;
          case LowMode::kPhone:
            if (fix.kind != kPhone && Bern(rng, 0.6)) {
              nf.kind = kPhone;
              nf.yaw = phone_yaw + DegToRad(N(rng, 2.0));
              nf.until = t + U(rng, 1.5, 5.0);
            } else {
              nf.kind = kDaydream;
              nf.yaw = DegToRad(N(rng, 2.0));
              nf.until = t + U(rng, 1.0, 4.0);
            }
            break;
          case LowMode::kStare:
            if (fix.kind != kStare && Bern(rng, 0.65)) {
              nf.kind = kStare;
              nf.yaw = DegToRad(U(rng, 12, 40)) * (Bern(rng, 0.5) ? 1 : -1);
              nf.until = t + U(rng, 2.5, 8.0);
            } else {
              nf.kind = kDaydream;
              nf.yaw = DegToRad(N(rng, 2.0));
              nf.until = t + U(rng, 1.0, 3.0);
            }
            break;
          case LowMode::kShifting: {
            // As many shifts as a regular driver, to nothing: random directions off the road,
            // the driver's own fixed directions, the mirrors; and the road ahead between them.
            const double v = U(rng, 0, 1);
            if (v < 0.3) {
              nf.kind = kStare;
              nf.yaw = DegToRad(U(rng, 10, 50)) * (Bern(rng, 0.5) ? 1 : -1);
            } else if (v < 0.55) {
              nf.kind = kStare;
              nf.yaw = fixed_dirs[static_cast<size_t>(UI(rng, 0, static_cast<int>(fixed_dirs.size()) - 1))] +
                       DegToRad(N(rng, 1.5));
            } else if (v < 0.65) {
              nf.kind = kCheck;
              nf.yaw = DegToRad(Bern(rng, 0.5) ? mirrors.interior : mirrors.near_side);
            } else {
              nf.kind = kAhead;
              nf.yaw = DegToRad(N(rng, drv.ahead_sd_deg));
            }
            nf.until = t + U(rng, 0.35, 1.3);
            break;
          }
          case LowMode::kLate:
            nf.kind = kAhead;
            nf.yaw = DegToRad(N(rng, drv.ahead_sd_deg));
            nf.until = t + U(rng, 2.0, 5.0);
            break;
          default:
            nf.kind = kAhead;
            nf.yaw = DegToRad(N(rng, drv.ahead_sd_deg));
            nf.until = t + U(rng, drv.ahead_min_s, drv.ahead_max_s) *
                               (mode == LowMode::kSlowPursuit ? 1.8 : 1.0);
        }
      }
      fix = nf;
      new_fix = true;
    }
    double gaze = gaze_of(fix, e, t);
    if (fix.kind == kUser && std::abs(gaze) > DegToRad(75)) fix.until = t;  // let go
    goals.push_back({w.head_gain * gaze + DegToRad(w.head_bias_deg), new_fix});
    new_fix = false;
    if (goals.size() <= lag_n) continue;  // the head has not moved yet
    const Goal& lagged = goals[goals.size() - 1 - lag_n];
    if (lagged.new_fix) {
      head_from = head;
      sacc_t0 = t;
    }
    const double goal = lagged.yaw;
    if (mode == LowMode::kSlowPursuit) {
      head += AngleDiffRad(goal, head) * std::min(1.0, hdt / slow_tau);
    } else {
      const double u = std::clamp((t - sacc_t0) / drv.saccade_s, 0.0, 1.0);
      head = WrapRad(head_from + u * AngleDiffRad(goal, head_from));
    }
    // Measurement.
    const auto h =
        meter.Measure(t, RadToDeg(head),
                      fix.kind == kPhone ? phone_pitch
                                         : (fix.kind == kInstrument ? mirrors.instrument_pitch : -4.0),
                      hdt, rng);
    if (h) out.head.push_back(*h);
  }
  return out;
}

std::string Describe(const WorldParams& w) {
  std::string s = fmt::format(
      "family: {}\nsite: {}\nkeep_left: {}\napproach_m: {:.1f}\nexit_m: {:.1f}\nv_max_mps: {:.2f}\n"
      "wait_max_s: {:.2f}\nparked_density: {:.3f}\ntraffic_headway_s: {:.2f}\np_lead: {:.3f}\n"
      "pedestrians: {}\ncrossers_max: {}\ncyclists_max: {}\nperception_hz: {:.1f}\n"
      "sensor_range_m: {:.1f}\nsensor_half_fov_deg: {:.1f}\np_detect: {:.3f}\n"
      "position_noise_m: {:.3f}\np_sizes: {:.2f}\nclutter_per_scan: {:.3f}\nid_switch_per_s: {:.3f}\n"
      "head_hz: {:.1f}\nhead_gain: {:.3f}\nhead_lag_s: {:.3f}\nhead_bias_deg: {:.2f}\neye_offset_m: {:.3f}\n"
      "head_noise_deg: {:.2f}\noutlier_rate: {:.3f}\nlow_confidence_rate: {:.3f}\n"
      "dropout_beyond_deg: {:.1f}\ngap_rate_per_s: {:.3f}\nhas_pitch: {}\ndrivers: {}\n"
      "laps_per_driver: {}\nlow_share: {:.2f}\nlow_modes:",
      w.family, SiteKindName(w.site), w.keep_left, w.approach_m, w.exit_m, w.v_max_mps,
      w.wait_max_s, w.parked_density, w.traffic_headway_s, w.p_lead, w.pedestrians, w.crossers_max,
      w.cyclists_max, w.perception_hz, w.sensor_range_m, w.sensor_half_fov_deg, w.p_detect,
      w.position_noise_m, w.p_sizes, w.clutter_per_scan, w.id_switch_per_s, w.head_hz, w.head_gain,
      w.head_lag_s, w.head_bias_deg, w.eye_offset_m, w.head_noise_deg, w.outlier_rate, w.low_confidence_rate,
      w.dropout_beyond_deg, w.gap_rate_per_s, w.has_pitch, w.drivers, w.laps_per_driver,
      w.low_share);
  for (const auto& [m, p] : w.low_modes) s += fmt::format(" {}={:.2f}", LowModeName(m), p);
  return s + "\n";
}

}  // namespace

const char* SiteKindName(SiteKind k) {
  switch (k) {
    case SiteKind::kTJunction: return "t_junction";
    case SiteKind::kCrossroads: return "crossroads";
    case SiteKind::kRoundabout: return "roundabout";
    case SiteKind::kCrossing: return "crossing";
    case SiteKind::kArterial: return "arterial";
  }
  return "t_junction";
}

const char* LowModeName(LowMode m) {
  switch (m) {
    case LowMode::kEngaged: return "engaged";
    case LowMode::kDaydream: return "daydream";
    case LowMode::kPhone: return "phone";
    case LowMode::kStare: return "stare";
    case LowMode::kOneSide: return "one_side";
    case LowMode::kLate: return "late";
    case LowMode::kSlowPursuit: return "slow_pursuit";
    case LowMode::kShifting: return "shifting";
  }
  return "engaged";
}

std::vector<std::string> WorldFamilies() {
  return {"junction", "crossroads", "roundabout", "crossing", "harsh", "sparse", "arterial", "fast"};
}

Result<WorldParams> DrawWorld(const std::string& family, uint64_t seed) {
  const auto fams = WorldFamilies();
  if (std::find(fams.begin(), fams.end(), family) == fams.end()) {
    return InvalidInput(fmt::format("simulate: unknown world family '{}' (families: {})", family,
                                    fmt::join(fams, ", ")));
  }
  uint64_t h = 1469598103934665603ULL;  // FNV-1a of the name: the same on every platform
  for (char c : family) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
  Rng r(seed * 2654435761ULL + h);
  WorldParams w;
  w.family = family;
  const SiteKind any[] = {SiteKind::kTJunction, SiteKind::kCrossroads, SiteKind::kRoundabout,
                          SiteKind::kCrossing};
  w.site = any[UI(r, 0, 3)];
  w.keep_left = Bern(r, 0.5);
  w.approach_m = U(r, 90, 140);
  w.exit_m = U(r, 60, 100);
  w.v_max_mps = U(r, 8, 12);
  w.wait_max_s = U(r, 3, 8);
  w.parked_density = U(r, 0.3, 0.7);
  w.traffic_headway_s = U(r, 4, 9);
  w.p_lead = U(r, 0.2, 0.5);
  w.pedestrians = UI(r, 3, 10);
  w.crossers_max = UI(r, 1, 3);
  w.cyclists_max = UI(r, 0, 2);
  w.perception_hz = 10;
  w.sensor_range_m = U(r, 35, 60);
  w.sensor_half_fov_deg = U(r, 60, 85);
  w.p_detect = U(r, 0.85, 0.96);
  w.position_noise_m = U(r, 0.1, 0.3);
  w.p_sizes = Bern(r, 0.7) ? 1.0 : 0.0;
  w.clutter_per_scan = U(r, 0.1, 0.4);
  w.id_switch_per_s = U(r, 0.0, 0.02);
  w.head_hz = Bern(r, 0.5) ? 30 : 25;
  w.head_gain = U(r, 0.6, 1.0);
  w.head_bias_deg = U(r, -2, 2);
  w.eye_offset_m = U(r, 0, 0.15);
  w.head_noise_deg = U(r, 1.0, 2.5);
  w.outlier_rate = U(r, 0.005, 0.02);
  w.low_confidence_rate = U(r, 0.01, 0.04);
  w.dropout_beyond_deg = U(r, 55, 70);
  w.gap_rate_per_s = U(r, 0.02, 0.08);
  w.has_pitch = true;
  w.drivers = 5;
  w.laps_per_driver = 5;
  w.low_share = 0.4;
  using M = LowMode;
  const std::vector<std::pair<M, double>> all = {{M::kDaydream, 1}, {M::kPhone, 1}, {M::kStare, 1},
                                                 {M::kOneSide, 1}, {M::kLate, 1},
                                                 {M::kSlowPursuit, 1}};
  if (family == "junction") {
    w.site = SiteKind::kTJunction;
    w.low_modes = {{M::kDaydream, 1}, {M::kPhone, 1}, {M::kStare, 1}, {M::kOneSide, 1}};
  } else if (family == "crossroads") {
    w.site = SiteKind::kCrossroads;
    w.traffic_headway_s = U(r, 3, 6);
    w.p_lead = U(r, 0.5, 0.8);
    w.head_gain = U(r, 0.6, 1.0);
    w.low_modes = {{M::kDaydream, 2}, {M::kLate, 1}, {M::kSlowPursuit, 1}, {M::kStare, 1}};
  } else if (family == "roundabout") {
    w.site = SiteKind::kRoundabout;
    w.parked_density = U(r, 0.1, 0.4);
    w.cyclists_max = UI(r, 1, 3);
    w.clutter_per_scan = U(r, 0.3, 0.8);
    w.head_noise_deg = U(r, 1.5, 3.0);
    w.head_gain = U(r, 0.6, 1.0);
    w.low_modes = {{M::kStare, 1}, {M::kOneSide, 1}, {M::kPhone, 1}, {M::kSlowPursuit, 1}};
  } else if (family == "crossing") {
    w.site = SiteKind::kCrossing;
    w.parked_density = U(r, 0.8, 0.95);
    w.pedestrians = UI(r, 8, 16);
    w.crossers_max = UI(r, 2, 5);
    w.p_lead = U(r, 0.4, 0.7);
    w.low_modes = {{M::kDaydream, 2}, {M::kPhone, 1}, {M::kLate, 1}, {M::kStare, 1}};
  } else if (family == "harsh") {
    w.head_noise_deg = U(r, 3, 5);
    w.outlier_rate = U(r, 0.03, 0.06);
    w.low_confidence_rate = U(r, 0.04, 0.08);
    w.gap_rate_per_s = U(r, 0.1, 0.2);
    w.p_detect = U(r, 0.65, 0.8);
    w.position_noise_m = U(r, 0.4, 0.6);
    w.clutter_per_scan = U(r, 0.8, 1.5);
    w.id_switch_per_s = U(r, 0.03, 0.08);
    w.head_gain = U(r, 0.6, 1.0);
    w.head_bias_deg = U(r, -4, 4);
    w.eye_offset_m = U(r, 0.2, 0.4);
    w.has_pitch = Bern(r, 0.5);
    w.head_hz = 15;
    w.perception_hz = Bern(r, 0.5) ? 5 : 10;
    w.p_sizes = 0.0;
    w.low_modes = all;
  } else if (family == "arterial") {
    // Written after the engagement decision was tuned, and kept unseen until its changes for
    // issue #12's second pass were final: a two-lane-each-way arterial road, faster traffic,
    // a slip road merging from the near side, vehicles overtaking beside the ego, few parked
    // cars, a signalised crossing, often a lead car.
    w.site = SiteKind::kArterial;
    w.approach_m = U(r, 120, 170);
    w.exit_m = U(r, 80, 120);
    w.v_max_mps = U(r, 12, 16);
    w.parked_density = U(r, 0.0, 0.25);
    w.traffic_headway_s = U(r, 3, 7);
    w.p_lead = U(r, 0.5, 0.9);
    w.pedestrians = UI(r, 2, 8);
    w.crossers_max = UI(r, 0, 3);
    w.head_gain = U(r, 0.6, 1.0);
    w.eye_offset_m = U(r, 0.05, 0.25);
    w.low_modes = {{M::kDaydream, 2}, {M::kPhone, 1}, {M::kStare, 1}, {M::kOneSide, 1},
                   {M::kLate, 1}, {M::kSlowPursuit, 1}};
  } else if (family == "sparse") {
    w.parked_density = U(r, 0.0, 0.2);
    w.traffic_headway_s = U(r, 12, 25);
    w.pedestrians = UI(r, 0, 3);
    w.crossers_max = UI(r, 0, 1);
    w.p_lead = U(r, 0.0, 0.2);
    w.low_modes = all;
  } else if (family == "fast") {
    // Inattention that is not slow (issue #20): low drivers shift gaze as often as regular ones,
    // to nothing or to fixed directions; regular drivers hold long looks on road users and
    // glance at the mirrors and the instruments; any site; head 15-60 Hz.
    w.head_hz = U(r, 15, 60);
    w.long_looks_and_mirrors = true;
    w.low_modes = {{M::kShifting, 3}, {M::kStare, 1}, {M::kPhone, 1}, {M::kOneSide, 1}};
  }
  // The head turns 0.6-1.0 of the way to the gaze and trails it by up to 0.3 s (every family).
  w.head_lag_s = U(r, 0.0, 0.3);
  return w;
}

Result<StudySummary> WriteWorldStudy(const std::string& out_dir, const WorldParams& w,
                                     uint64_t seed, const Progress& progress) {
  if (w.low_modes.empty() || w.drivers < 1 || w.laps_per_driver < 1 || !(w.head_hz > 0) ||
      !(w.perception_hz > 0)) {
    return InvalidInput("simulate: the world needs drivers, laps, rates and low modes");
  }
  Rng rng(seed * 6364136223846793005ULL + 1442695040888963407ULL);
  // Which laps are low, and how they fail.
  const int total = w.drivers * w.laps_per_driver;
  std::vector<LowMode> modes(static_cast<size_t>(total), LowMode::kEngaged);
  {
    std::vector<size_t> order(modes.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    const int n_low = static_cast<int>(std::lround(w.low_share * total));
    double wsum = 0;
    for (const auto& [m, p] : w.low_modes) wsum += p;
    for (int k = 0; k < n_low; ++k) {
      // Modes in proportion to their weights, cycling so each appears.
      double r = std::fmod((k + 0.5) / n_low * wsum + U(rng, 0, 1e-9), wsum);
      LowMode m = w.low_modes.back().first;
      for (const auto& [mm, p] : w.low_modes) {
        if (r < p) {
          m = mm;
          break;
        }
        r -= p;
      }
      modes[order[static_cast<size_t>(k)]] = m;
    }
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return IoError(fmt::format("{}: cannot create folder ({})", out_dir, ec.message()));
  StudySummary summary;
  std::string truth = "driver,lap,attention,scenario,behaviour\n";
  size_t done = 0;
  for (int di = 0; di < w.drivers; ++di) {
    const std::string name(1, static_cast<char>('A' + di));
    const std::string dir = (fs::path(out_dir) / ("drive_" + name)).string();
    auto writer = io::DriveFolderWriter::Create(dir);
    if (!writer) return writer.status();
    Rng drng(seed * 1000003ULL + static_cast<uint64_t>(di) * 7919ULL + 11);
    const Driver drv = DrawDriver(drng);
    const Vec2 eye{U(drng, 1.0, 1.5), (w.keep_left ? -1.0 : 1.0) * U(drng, 0.3, 0.4)};
    const double off_a = U(drng, 0, 2 * kPi);
    DriveMeta meta;
    meta.drive = "drive_" + name;
    meta.driver = name;
    meta.eye_point_m = Add(eye, Scale(Dir(off_a), w.eye_offset_m));
    double t = 1700000000.0 + 86400.0 * di;
    double last_head_t = -1e300, ego_next = t;
    for (int lap = 1; lap <= w.laps_per_driver; ++lap) {
      const LowMode mode = modes[static_cast<size_t>(di * w.laps_per_driver + lap - 1)];
      Rng lrng(seed * 2000003ULL + static_cast<uint64_t>(di) * 1009ULL +
               static_cast<uint64_t>(lap) * 13ULL);
      LapOut out = SimulateWorldLap(w, drv, mode, t, static_cast<int64_t>(lap) * 10000000LL, eye,
                                    lrng);
      const double t_end = out.ego.back().t + 0.01;
      for (const auto& e : out.ego) {
        if (e.t + 1e-9 < ego_next) continue;
        writer->Write(EgoPose{e.t, e.x, e.y, WrapRad(e.heading), e.speed});
        ++summary.ego_rows;
        ego_next = e.t + 0.1;
      }
      for (const auto& h : out.head) {
        if (h.t < last_head_t + 1e-3) continue;
        writer->Write(h);
        last_head_t = h.t;
        ++summary.head_rows;
      }
      std::stable_sort(out.objects.begin(), out.objects.end(),
                       [](const auto& a, const auto& b) { return a.first.t < b.first.t; });
      for (const auto& [d, n] : out.objects) writer->Write(d, n);
      summary.object_rows += out.objects.size();
      meta.laps.push_back({lap, t, t_end});
      truth += fmt::format("{},{},{},{},{}\n", name, lap,
                           mode == LowMode::kEngaged ? "regular" : "low",
                           out.pedestrians_at_site ? "II" : "I", LowModeName(mode));
      summary.driven_s += t_end - t;
      t = t_end + 1.0;  // the ego is brought back to the start of the approach
      ++summary.laps;
      if (progress) progress(++done, static_cast<size_t>(total));
    }
    HEED_RETURN_IF_ERROR(writer->Finish(meta));
    summary.drive_dirs.push_back(dir);
    ++summary.drives;
  }
  Site site;
  site.name = "site";
  const double r = w.site == SiteKind::kRoundabout ? 50.0 : 45.0;
  site.rings.push_back(Polygon{{{-r, -r}, {r, -r}, {r, r}, {-r, r}}});
  site.bounds = BoundingBox(site.rings[0]);
  summary.sites_path = (fs::path(out_dir) / "sites.geojson").string();
  HEED_RETURN_IF_ERROR(io::WriteSitesGeoJson(summary.sites_path, {site}));
  summary.truth_path = (fs::path(out_dir) / "truth.csv").string();
  HEED_RETURN_IF_ERROR(io::WriteFileAtomically(summary.truth_path, truth));
  HEED_RETURN_IF_ERROR(
      io::WriteFileAtomically((fs::path(out_dir) / "world.txt").string(), Describe(w)));
  return summary;
}

}  // namespace heed::sim
