// Evaluation of the live monitor (docs/evaluation.md, "Live monitor"): writes a simulated drive
// with scripted episodes and their truth -- phone-down glances, long stares at nothing, head
// dropouts, repeated short glances away (vats), a pedestrian walking into the path while the
// driver faces forward, and a driver following a crossing cyclist with the head turned 25-42 deg
// (attention, not a distraction) -- between stretches of attentive driving, then replays it with
// the object-aware (M11) and the head-only policy and prints episode recall, detection delay and
// false warnings per hour side by side.
//
//   heed_monitor_eval --out DIR [--hours 1] [--seed 1]
//
// DIR gets drive/ (a drive folder, M2), episodes.csv (the truth) and events_<policy>.csv.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "heed/core/angles.h"
#include "heed/io/drive_folder_writer.h"
#include "heed/monitor/replay.h"

namespace {

using heed::DegToRad;
using heed::Detection;
using heed::ObjectClass;
using heed::RadToDeg;
using Rng = std::mt19937_64;
namespace fs = std::filesystem;
namespace mon = heed::monitor;

double U(Rng& r, double a, double b) { return std::uniform_real_distribution<double>(a, b)(r); }
double N(Rng& r, double sd) { return std::normal_distribution<double>(0.0, sd)(r); }
bool Bern(Rng& r, double p) { return U(r, 0.0, 1.0) < p; }

enum class Episode { kPhone, kStare, kDropout, kVats, kPedestrian, kCyclist };
constexpr Episode kEpisodes[] = {Episode::kPhone, Episode::kStare,      Episode::kDropout,
                                 Episode::kVats,  Episode::kPedestrian, Episode::kCyclist};
const char* Name(Episode e) {
  switch (e) {
    case Episode::kPhone:
      return "phone_down";
    case Episode::kStare:
      return "long_stare";
    case Episode::kDropout:
      return "head_dropout";
    case Episode::kVats:
      return "glances_away";
    case Episode::kPedestrian:
      return "pedestrian_into_path";
    case Episode::kCyclist:
      return "watching_cyclist";
  }
  return "?";
}
// Whether a warning is the right answer to the episode (watching a cyclist is attention).
bool WantsWarning(Episode e) { return e != Episode::kCyclist; }

struct Truth {
  Episode kind;
  double start, end;
};

// A road user in the map frame: p(t) = p0 + v (t - t0), present in [t_begin, t_end].
struct Agent {
  int64_t id;
  ObjectClass cls;
  const char* name;
  double width, length;
  double x0, y0, vx, vy, t0, t_begin, t_end;
  double X(double t) const { return x0 + vx * (t - t0); }
  double Y(double t) const { return y0 + vy * (t - t0); }
};

// The ego drives along the map x axis (heading 0); the vehicle frame is the map shifted by the
// ego's position. Speed: 8 m/s, or stopped (waiting at a crossing) during the episodes with a
// crossing road user.
struct World {
  std::vector<double> stop_from, stop_to;  // stopped intervals
  double Speed(double t) const {
    for (size_t i = 0; i < stop_from.size(); ++i) {
      if (t >= stop_from[i] && t < stop_to[i]) return 0.0;
    }
    return 8.0;
  }
};

struct Plan {
  std::vector<Truth> episodes;
  std::vector<Agent> agents;
  World world;
  double t0 = 1700000000.0, t1 = 0.0;
};

Plan MakePlan(double hours, uint64_t seed) {
  Rng rng(seed * 7717 + 3);
  Plan p;
  double t = p.t0 + 5.0;
  std::vector<Episode> order;
  const double end = p.t0 + hours * 3600.0;
  while (t < end - 60.0) {
    if (order.empty()) {
      order.assign(std::begin(kEpisodes), std::end(kEpisodes));
      std::shuffle(order.begin(), order.end(), rng);
    }
    t += U(rng, 20.0, 40.0);  // attentive driving
    const Episode e = order.back();
    order.pop_back();
    double d = 0.0;
    switch (e) {
      case Episode::kPhone:
      case Episode::kStare:
        d = U(rng, 3.5, 8.0);
        break;
      case Episode::kDropout:
        d = U(rng, 2.5, 6.0);
        break;
      case Episode::kVats:
        d = 5 * 2.4 + 4 * 1.0;  // five 2.4 s glances away, 1 s on the road between
        break;
      case Episode::kPedestrian:
        d = 4.0;
        break;
      case Episode::kCyclist:
        d = 4.0;
        break;
    }
    p.episodes.push_back({e, t, t + d});
    t += d;
  }
  p.t1 = t + 20.0;
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  double hours = 1.0;
  uint64_t seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--out") {
      out = argv[i + 1];
    } else if (a == "--hours") {
      hours = std::atof(argv[i + 1]);
    } else if (a == "--seed") {
      seed = std::strtoull(argv[i + 1], nullptr, 10);
    } else {
      std::fprintf(stderr, "usage: heed_monitor_eval --out DIR [--hours H] [--seed S]\n");
      return 2;
    }
  }
  if (out.empty() || !(hours > 0.0)) {
    std::fprintf(stderr, "usage: heed_monitor_eval --out DIR [--hours H] [--seed S]\n");
    return 2;
  }
  Plan plan = MakePlan(hours, seed);
  Rng rng(seed * 104729 + 11);

  // Road users: parked cars along both kerbs, pedestrians standing on the sidewalks, oncoming
  // traffic; per episode a pedestrian walking into the path or a cyclist crossing.
  const double t0 = plan.t0, t1 = plan.t1;
  // Ego position by integration at 100 Hz (stops are exact).
  const double dt = 0.01;
  std::vector<double> ego_x;
  for (const Truth& e : plan.episodes) {
    if (e.kind == Episode::kPedestrian || e.kind == Episode::kCyclist) {
      plan.world.stop_from.push_back(e.start - 2.0);
      plan.world.stop_to.push_back(e.end + 1.0);
    }
  }
  {
    double x = 0.0;
    for (double t = t0; t <= t1 + 1.0; t += dt) {
      ego_x.push_back(x);
      x += plan.world.Speed(t) * dt;
    }
  }
  auto EgoX = [&](double t) {
    const size_t i = std::min(ego_x.size() - 1, static_cast<size_t>(std::max(0.0, (t - t0) / dt)));
    return ego_x[i];
  };
  const double route_len = ego_x.back() + 60.0;
  int64_t next_id = 1;
  for (double side : {-1.0, 1.0}) {
    for (double x = U(rng, 0, 10); x < route_len; x += U(rng, 8.0, 30.0)) {
      plan.agents.push_back({next_id++, ObjectClass::kVehicle, "car", 1.8, 4.5, x, side * 5.5, 0, 0,
                             t0, t0, t1});
    }
    for (double x = U(rng, 0, 60); x < route_len; x += U(rng, 40.0, 120.0)) {
      plan.agents.push_back({next_id++, ObjectClass::kPedestrian, "pedestrian", 0.5, 0.5, x,
                             side * U(rng, 7.5, 9.0), 0, 0, t0, t0, t1});
    }
  }
  for (double t = t0; t < t1; t += U(rng, 6.0, 20.0)) {
    // Oncoming car at 8 m/s in the other lane, met ~40 m ahead at t.
    const double x_meet = EgoX(t) + 40.0;
    plan.agents.push_back({next_id++, ObjectClass::kVehicle, "car", 1.8, 4.5, x_meet, 3.5, -8.0, 0,
                           t, t - 10.0, t + 10.0});
  }
  for (const Truth& e : plan.episodes) {
    const double x = EgoX(e.start);  // stopped: the ego stays here during the episode
    if (e.kind == Episode::kPedestrian) {
      // From the left sidewalk at 10 m ahead into the path at 1.3 m/s (reaches y = 0 at ~5.4 s).
      plan.agents.push_back({next_id++, ObjectClass::kPedestrian, "pedestrian", 0.5, 0.5, x + 10.0,
                             7.0, 0.0, -1.3, e.start, e.start, e.start + 12.0});
    } else if (e.kind == Episode::kCyclist) {
      // Crossing 11 m ahead from the left at 1.2 m/s: bearing 42 deg at the start, 25 deg at 4 s.
      plan.agents.push_back({next_id++, ObjectClass::kCyclist, "bicycle", 0.6, 1.8, x + 11.0, 9.9,
                             0.0, -1.2, e.start, e.start, e.start + 18.0});
    }
  }

  // Files.
  const std::string drive = (fs::path(out) / "drive").string();
  fs::create_directories(out);
  auto writer = heed::io::DriveFolderWriter::Create(drive);
  if (!writer) {
    std::fprintf(stderr, "%s\n", writer.status().message().c_str());
    return 4;
  }
  const heed::Vec2 eye{1.2, -0.35};
  for (double t = t0; t < t1; t += 0.1) {
    writer->Write(heed::EgoPose{t, EgoX(t), 0.0, 0.0, plan.world.Speed(t)});
  }
  // Perception at 10 Hz: road users 0.5-40 m ahead within 80 deg, 90 % detected.
  auto visible = [&](const Agent& a, double t, double* vx, double* vy) {
    if (t < a.t_begin || t > a.t_end) return false;
    *vx = a.X(t) - EgoX(t);
    *vy = a.Y(t);
    return *vx > 0.5 && std::hypot(*vx, *vy) < 40.0 &&
           std::abs(std::atan2(*vy, *vx)) < DegToRad(80);
  };
  std::vector<size_t> near;  // agents near the ego, refreshed each step
  for (double t = t0; t < t1; t += 0.1) {
    const double ex = EgoX(t);
    near.clear();
    for (size_t i = 0; i < plan.agents.size(); ++i) {
      const Agent& a = plan.agents[i];
      if (t < a.t_begin || t > a.t_end) continue;
      if (a.X(t) < ex - 5 || a.X(t) > ex + 45) continue;
      near.push_back(i);
    }
    for (size_t i : near) {
      double vx, vy;
      const Agent& a = plan.agents[i];
      if (!visible(a, t, &vx, &vy) || !Bern(rng, 0.9)) continue;
      Detection d;
      d.t = t;
      d.cls = a.cls;
      d.id = a.id;
      d.x_m = vx + N(rng, 0.15);
      d.y_m = vy + N(rng, 0.15);
      d.width_m = a.width;
      d.length_m = a.length;
      writer->Write(d, a.name);
    }
  }
  // The head at 30 Hz.
  size_t ep = 0;
  double fix_until = t0, fix_yaw = 0.0, fix_pitch = -5.0;
  int64_t fix_agent = -1;
  double yaw = 0.0;
  double gap_until = -1.0;
  for (double t = t0; t < t1; t += 1.0 / 30.0) {
    while (ep < plan.episodes.size() && t >= plan.episodes[ep].end) ++ep;
    const Truth* e = ep < plan.episodes.size() && t >= plan.episodes[ep].start
                         ? &plan.episodes[ep]
                         : nullptr;
    const double ex = EgoX(t);
    double target = 0.0, pitch = -5.0;
    bool face = true;
    if (e != nullptr) {
      fix_until = t;  // after an episode, a fresh fixation
      fix_agent = -1;
      const double u = t - e->start;
      switch (e->kind) {
        case Episode::kPhone:
          target = N(rng, 1.0) + 2.0;
          pitch = -38.0;
          break;
        case Episode::kStare:
          if (u < 1.0 / 30.0) fix_yaw = U(rng, 48.0, 58.0) * (Bern(rng, 0.5) ? 1 : -1);
          target = fix_yaw;
          break;
        case Episode::kDropout:
          face = false;
          break;
        case Episode::kVats: {
          const double phase = std::fmod(u, 3.4);
          if (u < 1.0 / 30.0) fix_yaw = U(rng, 48.0, 58.0) * (Bern(rng, 0.5) ? 1 : -1);
          target = phase < 2.4 ? fix_yaw : 0.0;
          break;
        }
        case Episode::kPedestrian:
          target = 0.0;  // facing forward, never at the pedestrian
          break;
        case Episode::kCyclist: {
          for (const Agent& a : plan.agents) {
            if (a.cls == ObjectClass::kCyclist && a.t0 == e->start) {
              target = RadToDeg(std::atan2(a.Y(t) - eye.y, a.X(t) - ex - eye.x));
            }
          }
          break;
        }
      }
    } else {
      if (t >= fix_until) {
        // Attentive: a road user in view (half the time), a mirror check, or the road ahead.
        fix_agent = -1;
        const double r = U(rng, 0, 1);
        if (r < 0.5) {
          std::vector<size_t> cand;
          for (size_t i : near) {
            double vx, vy;
            if (visible(plan.agents[i], t, &vx, &vy) && vx < 20 &&
                std::abs(std::atan2(vy, vx)) < DegToRad(45)) {
              cand.push_back(i);
            }
          }
          if (!cand.empty()) {
            fix_agent = static_cast<int64_t>(cand[static_cast<size_t>(U(rng, 0, cand.size()))]);
            fix_until = t + U(rng, 0.4, 1.0);
          }
        } else if (r < 0.58) {
          fix_yaw = U(rng, 30.0, 40.0) * (Bern(rng, 0.5) ? 1 : -1);  // a mirror
          fix_pitch = -8.0;
          fix_until = t + U(rng, 0.4, 0.8);
        }
        if (fix_agent < 0 && !(r >= 0.5 && r < 0.58)) {
          fix_yaw = N(rng, 3.0);
          fix_pitch = -5.0;
          fix_until = t + U(rng, 0.5, 1.5);
        }
      }
      if (fix_agent >= 0) {
        const Agent& a = plan.agents[static_cast<size_t>(fix_agent)];
        target = RadToDeg(std::atan2(a.Y(t) - eye.y, a.X(t) - ex - eye.x));
      } else {
        target = fix_yaw;
        pitch = fix_pitch;
      }
    }
    yaw += std::clamp(target - yaw, -12.0, 12.0);  // ~360 deg/s saccades at 30 Hz
    if (t >= gap_until && Bern(rng, 0.05 / 30.0)) gap_until = t + U(rng, 0.3, 1.2);  // camera gaps
    if (t < gap_until) continue;
    heed::HeadSample h;
    h.t = t;
    if (face) {
      h.yaw_deg = yaw + N(rng, 1.5);
      h.pitch_deg = pitch + N(rng, 2.0);
      h.roll_deg = N(rng, 2.0);
      h.confidence = U(rng, 0.7, 1.0);
      if (Bern(rng, 0.03)) h.confidence = U(rng, 0.1, 0.45);
    } else {
      h.confidence = 0.0;
    }
    writer->Write(h);
  }
  heed::DriveMeta meta;
  meta.drive = "monitor_eval";
  meta.driver = "M";
  meta.eye_point_m = eye;
  if (auto st = writer->Finish(meta); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 4;
  }
  {
    std::ofstream f(fs::path(out) / "episodes.csv");
    f << "episode,kind,start,end,wants_warning\n";
    for (size_t i = 0; i < plan.episodes.size(); ++i) {
      const Truth& e = plan.episodes[i];
      f << fmt::format("{},{},{:.4f},{:.4f},{}\n", i + 1, Name(e.kind), e.start, e.end,
                       WantsWarning(e.kind) ? 1 : 0);
    }
  }

  // Replays and scoring. A rule row (distraction, vats, unattended, unavailable) answers an
  // episode that wants a warning when it comes in [start, end + 1 s]; any other rule row outside
  // those windows is a false warning (watching the cyclist included).
  constexpr double kGrace = 1.0;
  const double drive_h = (t1 - t0) / 3600.0;
  struct Score {
    std::map<std::string, std::pair<int, int>> recall;  // kind -> (detected, total)
    std::map<std::string, std::vector<double>> delays;
    int false_warnings = 0;
    std::map<std::string, int> false_by_kind;
    int cyclist_warned = 0, cyclist_total = 0;
    double wall_s = 0.0;
  };
  std::map<std::string, Score> scores;
  struct Config {
    const char* name;
    mon::Policy policy;
    bool strict;
  };
  const Config configs[] = {{"object-aware", mon::Policy::kObjectAware, false},
                            {"strict-glances", mon::Policy::kObjectAware, true},
                            {"head-only", mon::Policy::kHeadOnly, false}};
  for (const Config& config : configs) {
    mon::MonitorOptions o;
    o.policy = config.policy;
    o.excuse_relevant_only = config.strict;
    std::vector<mon::MonitorEvent> events;
    std::string csv = std::string(mon::kEventsHeader) + "\n";
    auto r = mon::ReplayDrive(drive, o, {}, {}, [&](const std::vector<mon::MonitorEvent>& b) {
      for (const auto& ev : b) {
        csv += mon::FormatEvent(ev) + "\n";
        events.push_back(ev);
      }
      return heed::Status::Ok();
    });
    if (!r) {
      std::fprintf(stderr, "%s\n", r.status().message().c_str());
      return 2;
    }
    std::ofstream(fs::path(out) / fmt::format("events_{}.csv", config.name)) << csv;
    Score& s = scores[config.name];
    s.wall_s = r->wall_s;
    std::vector<bool> used(events.size(), false);
    for (const Truth& e : plan.episodes) {
      double first = heed::kNaN;
      for (size_t i = 0; i < events.size(); ++i) {
        const auto& ev = events[i];
        const bool rule = ev.kind == mon::Kind::kDistraction || ev.kind == mon::Kind::kVats ||
                          ev.kind == mon::Kind::kUnattended || ev.kind == mon::Kind::kUnavailable;
        if (!rule || ev.t < e.start || ev.t > e.end + kGrace) continue;
        if (WantsWarning(e.kind)) {
          used[i] = true;
          if (std::isnan(first)) first = ev.t;
        }
      }
      if (e.kind == Episode::kCyclist) continue;
      auto& rc = s.recall[Name(e.kind)];
      ++rc.second;
      if (!std::isnan(first)) {
        ++rc.first;
        s.delays[Name(e.kind)].push_back(first - e.start);
      }
    }
    for (size_t i = 0; i < events.size(); ++i) {
      const auto& ev = events[i];
      const bool rule = ev.kind == mon::Kind::kDistraction || ev.kind == mon::Kind::kVats ||
                        ev.kind == mon::Kind::kUnattended || ev.kind == mon::Kind::kUnavailable;
      if (!rule || used[i]) continue;
      ++s.false_warnings;
      ++s.false_by_kind[mon::KindName(ev.kind)];
    }
    for (const Truth& e : plan.episodes) {
      if (e.kind != Episode::kCyclist) continue;
      ++s.cyclist_total;
      for (const auto& ev : events) {
        if (ev.kind == mon::Kind::kDistraction && ev.t >= e.start && ev.t <= e.end + kGrace) {
          ++s.cyclist_warned;
          break;
        }
      }
    }
  }

  // The table.
  fmt::print("Simulated drive: {:.2f} h, {} episodes (seed {}); files in {}\n\n", drive_h,
             plan.episodes.size(), seed, out);
  fmt::print("| episode | n | object-aware: recall, median delay s | strict-glances | "
             "head-only |\n|---|---|---|---|---|\n");
  auto median = [](std::vector<double> v) {
    if (v.empty()) return heed::kNaN;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  for (Episode e : kEpisodes) {
    if (e == Episode::kCyclist) continue;
    std::string row;
    int n = 0;
    for (const Config& config : configs) {
      const Score& sc = scores[config.name];
      const auto r = sc.recall.count(Name(e)) ? sc.recall.at(Name(e)) : std::pair<int, int>{0, 0};
      const auto d = sc.delays.count(Name(e)) ? sc.delays.at(Name(e)) : std::vector<double>{};
      n = r.second;
      row += fmt::format(" {}/{}, {:.2f} |", r.first, r.second, median(d));
    }
    fmt::print("| {} | {} |{}\n", Name(e), n, row);
  }
  for (const char* p : {"object-aware", "strict-glances", "head-only"}) {
    const auto& s = scores[p];
    std::string kinds;
    for (const auto& [k, n] : s.false_by_kind) kinds += fmt::format(" {} {}", k, n);
    fmt::print("\n{}: false warnings {} ({:.1f} per hour;{}), distraction while watching the "
               "crossing cyclist {}/{}, replay {:.2f} s",
               p, s.false_warnings, s.false_warnings / drive_h, kinds.empty() ? " none" : kinds,
               s.cyclist_warned, s.cyclist_total, s.wall_s);
  }
  fmt::print("\n");
  return 0;
}
