#include "heed/report/tables.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "heed/core/angles.h"

namespace heed::report {
namespace {

std::string Num(double v) { return fmt::format("{:.10g}", v); }
std::string Opt(const std::optional<double>& v) { return v ? Num(*v) : std::string(); }

}  // namespace

std::string CasesCsv(const std::vector<attention::CaseResult>& cases,
                     const std::vector<attention::CaseLabels>& labels) {
  std::string out =
      "case_id,drive,driver,lap,site,t_start,t_end,n_vehicle,n_pedestrian,n_vehicle_nohead,"
      "n_pedestrian_nohead,fv_vehicle,pv_vehicle,fv_pedestrian,pv_pedestrian,vehicle_share,"
      "head_coverage,s_vehicle,s_pedestrian,scenario,attention\n";
  for (size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i].c;
    const auto& m = cases[i].metrics;
    const auto& l = labels[i];
    out += fmt::format("{},{},{},{},{},{:.6f},{:.6f},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                       c.id, c.drive, c.driver, c.lap, c.site, c.t_start, c.t_end, m.vehicle.n,
                       m.pedestrian.n, m.vehicle.n_nohead, m.pedestrian.n_nohead,
                       Num(m.vehicle.fv()), Num(m.vehicle.pv()), Num(m.pedestrian.fv()),
                       Num(m.pedestrian.pv()), Opt(m.vehicle_share), Opt(m.head_coverage),
                       Opt(l.s_vehicle), Opt(l.s_pedestrian), l.scenario, l.attention);
  }
  return out;
}

std::string DetectionsCsv(const std::vector<attention::CaseResult>& cases) {
  std::string out =
      "case_id,objects_row,t,id,class,in_roi,has_head,head_yaw_deg,bearing_deg,half_width_deg,"
      "off_axis_deg,zone\n";
  for (const auto& c : cases) {
    for (const auto& d : c.detections) {
      out += fmt::format("{},{},{:.6f},{},{},{},{}", c.c.id, d.index + 2, d.t, d.id,
                         ObjectClassName(d.cls), d.in_roi ? 1 : 0, d.has_head ? 1 : 0);
      if (d.in_roi && d.has_head) {
        out +=
            fmt::format(",{},{},{},{},{}\n", Num(RadToDeg(d.head_yaw_rad)),
                        Num(RadToDeg(d.angles.bearing_rad)), Num(RadToDeg(d.angles.half_width_rad)),
                        Num(RadToDeg(attention::OffAxisRad(d.angles, d.head_yaw_rad))),
                        attention::GazeZoneName(d.zone));
      } else if (d.in_roi) {
        out += fmt::format(",,{},{},,\n", Num(RadToDeg(d.angles.bearing_rad)),
                           Num(RadToDeg(d.angles.half_width_rad)));
      } else {
        out += ",,,,,\n";
      }
    }
  }
  return out;
}

namespace {
std::string Nan(double v) { return std::isnan(v) ? std::string() : Num(v); }
}  // namespace

std::string CasesEvidenceCsv(const std::vector<attention::CaseResult>& cases) {
  std::string out =
      "case_id,evidence,evidence_left,evidence_right,evidence_vehicle,evidence_pedestrian,"
      "n_objects,mean_time_to_first_glance_s,pursuit_share,head_down_share,forward_hold_share,"
      "look_left_share,look_right_share,side_balance,attention_score,limiting,"
      "engaged_share,incidental_share,ahead_share,nothing_share,rest_share,available_share,"
      "glance_rate_per_min,users_glanced,users_present,both_sides_demanded,engaged_left_share,"
      "engaged_right_share,roi_engaged_share,shift_rate_per_min,still_off_share,saccade_share,"
      "present_left_share,present_right_share,head_noise_deg,head_gain,head_lag_s,head_bias_deg,"
      "calibration_support_s,fixation_s,fixations,pursuit_fix_share,still_user_fix_share,"
      "ahead_fix_share,nothing_fix_share,unexplained_fix_share,down_fix_share,users_looked,"
      "nothing_looks,moving_user_fix_share,static_user_fix_share,look_left_s,look_right_s,"
      "demand_left_s,demand_right_s,timing_score,timing_limiting,content_score\n";
  for (const auto& c : cases) {
    if (!c.evidence) continue;
    const auto& e = *c.evidence;
    out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", c.c.id, Num(e.evidence),
                       Nan(e.evidence_left), Nan(e.evidence_right), Nan(e.evidence_vehicle),
                       Nan(e.evidence_pedestrian), e.n_objects, Nan(e.mean_time_to_first_glance_s),
                       Num(e.pursuit_share), Num(e.head_down_share), Num(e.forward_hold_share),
                       Num(e.look_left_share), Num(e.look_right_share), Num(e.side_balance),
                       Num(e.attention_score), e.limiting);
    out.pop_back();  // the engagement columns follow
    out += fmt::format(",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", Num(e.engaged_share),
                       Num(e.incidental_share), Num(e.ahead_share), Num(e.nothing_share),
                       Num(e.rest_share), Num(e.available_share), Num(e.glance_rate_per_min),
                       e.users_glanced, e.users_present, e.both_sides_demanded ? 1 : 0,
                       Num(e.engaged_left_share), Num(e.engaged_right_share),
                       Num(e.roi_engaged_share), Num(e.shift_rate_per_min), Num(e.still_off_share));
    out.pop_back();
    out += fmt::format(",{},{},{},{}\n", Num(e.saccade_share), Num(e.present_left_share),
                       Num(e.present_right_share), Num(e.head_noise_deg));
    out.pop_back();  // what the head rests on (issue #20)
    const auto& k = e.content;
    out += fmt::format(",{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", Num(e.calibration.gain),
                       Num(e.calibration.lag_s), Num(e.calibration.bias_deg),
                       Num(e.calibration.support_s), Num(k.fixation_s), k.fixations,
                       Num(k.pursuit_share), Num(k.still_user_share), Num(k.ahead_share),
                       Num(k.nothing_share), Num(k.unexplained_share), Num(k.down_share),
                       k.users_looked, k.nothing_looks);
    out.pop_back();  // sides and what moves (issue #20, second pass)
    out += fmt::format(",{},{},{},{},{},{},{},{},{}\n", Num(k.moving_user_share),
                       Num(k.static_user_share), Num(k.look_left_s), Num(k.look_right_s),
                       Num(k.demand_left_s), Num(k.demand_right_s), Num(e.timing_score),
                       e.timing_limiting, Num(e.content_score));
  }
  return out;
}

std::string ObjectsAttentionCsv(const std::vector<attention::CaseResult>& cases) {
  std::string out =
      "case_id,id,class,n_detections,first_seen_t,last_seen_t,fv_s,pv_s,directed_s,looked_at,"
      "first_glance_t,time_to_first_glance_s,unobserved_s,pursuit_s,min_distance_m,speed_mps,"
      "near_path,side,relevance\n";
  for (const auto& c : cases) {
    if (!c.evidence) continue;
    for (const auto& o : c.evidence->objects) {
      out += fmt::format(
          "{},{},{},{},{:.6f},{:.6f},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", c.c.id, o.id,
          ObjectClassName(o.cls), o.n_detections, o.first_seen_t, o.last_seen_t, Num(o.fv_s),
          Num(o.pv_s), Num(o.directed_s), o.looked_at ? 1 : 0,
          std::isnan(o.first_glance_t) ? std::string() : fmt::format("{:.6f}", o.first_glance_t),
          Nan(o.time_to_first_glance_s), Num(o.unobserved_s), Num(o.pursuit_s),
          Num(o.min_distance_m), Num(o.speed_mps), o.near_path ? 1 : 0,
          o.side > 0 ? "left" : "right", Num(o.relevance));
    }
  }
  return out;
}

DriverTable BuildDriverTable(const std::vector<attention::CaseResult>& cases,
                             const std::vector<attention::CaseLabels>& labels) {
  // Per (driver, lap): 0 none, 1 insufficient, 2 regular, 3 low (the larger wins).
  std::map<std::string, std::map<int, int>> state;
  DriverTable t;
  for (size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i].c;
    t.max_lap = std::max(t.max_lap, c.lap);
    int v = 1;
    if (labels[i].eligible) v = labels[i].attention == "low" ? 3 : 2;
    int& s = state[c.driver][c.lap];
    s = std::max(s, v);
  }
  static const char* kNames[] = {"", "insufficient", "regular", "low"};
  for (const auto& [driver, laps] : state) {
    t.drivers.push_back(driver);
    std::vector<std::string> row(static_cast<size_t>(t.max_lap));
    for (const auto& [lap, v] : laps) row[static_cast<size_t>(lap - 1)] = kNames[v];
    t.cells.push_back(std::move(row));
  }
  return t;
}

std::string DriversCsv(const DriverTable& t) {
  std::string out = "driver";
  for (int l = 1; l <= t.max_lap; ++l) out += fmt::format(",lap_{}", l);
  out += "\n";
  for (size_t d = 0; d < t.drivers.size(); ++d) {
    out += t.drivers[d];
    for (const auto& cell : t.cells[d]) out += "," + cell;
    out += "\n";
  }
  return out;
}

std::string FormatDriverTable(const DriverTable& t) {
  size_t w0 = 6;
  for (const auto& d : t.drivers) w0 = std::max(w0, d.size());
  std::string out = fmt::format("{:<{}}", "driver", w0);
  for (int l = 1; l <= t.max_lap; ++l) out += fmt::format("  {:<12}", fmt::format("lap {}", l));
  out += "\n";
  for (size_t d = 0; d < t.drivers.size(); ++d) {
    out += fmt::format("{:<{}}", t.drivers[d], w0);
    for (const auto& cell : t.cells[d]) out += fmt::format("  {:<12}", cell.empty() ? "-" : cell);
    out += "\n";
  }
  return out;
}

}  // namespace heed::report
