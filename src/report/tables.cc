#include "heed/report/tables.h"

#include <algorithm>
#include <map>

#include <fmt/format.h>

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
        out += fmt::format(",{},{},{},{},{}\n", Num(RadToDeg(d.head_yaw_rad)),
                           Num(RadToDeg(d.angles.bearing_rad)),
                           Num(RadToDeg(d.angles.half_width_rad)),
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
