#include "heed/report/html_report.h"

#include <fcntl.h>  // renameat2
#include <stdio.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "heed/attention/analysis.h"
#include "heed/core/angles.h"
#include "heed/core/csv.h"
#include "heed/io/drive_folder.h"
#include "heed/report/svg.h"

namespace heed::report {
namespace fs = std::filesystem;
namespace {

struct CaseRow {
  std::map<std::string, std::string> v;  // column -> text
  double num(const std::string& k) const {
    double x = kNaN;
    const auto it = v.find(k);
    if (it != v.end()) ParseDouble(it->second, &x);
    return x;
  }
  const std::string& str(const std::string& k) const { return v.at(k); }
};

const char* kCaseColumns[] = {"case_id",
                              "drive",
                              "driver",
                              "lap",
                              "site",
                              "t_start",
                              "t_end",
                              "n_vehicle",
                              "n_pedestrian",
                              "n_vehicle_nohead",
                              "n_pedestrian_nohead",
                              "fv_vehicle",
                              "pv_vehicle",
                              "fv_pedestrian",
                              "pv_pedestrian",
                              "vehicle_share",
                              "head_coverage",
                              "s_vehicle",
                              "s_pedestrian",
                              "scenario",
                              "attention"};

Result<std::vector<CaseRow>> ReadCases(const std::string& path) {
  auto r = CsvReader::Open(path);
  if (!r) return r.status();
  std::vector<int> cols;
  for (const char* c : kCaseColumns) {
    auto col = (*r)->RequireColumn(c);
    if (!col) return col.status();
    cols.push_back(*col);
  }
  std::vector<CaseRow> out;
  while ((*r)->Next()) {
    CaseRow row;
    for (size_t i = 0; i < cols.size(); ++i) row.v[kCaseColumns[i]] = (*r)->Field(cols[i]);
    out.push_back(std::move(row));
  }
  if (!(*r)->status().ok()) return (*r)->status();
  if (out.empty()) return InvalidInput(path + ": no cases (the analysis found none)");
  return out;
}

std::string Pct(double v) { return std::isnan(v) ? "-" : fmt::format("{:.1f} %", 100 * v); }

std::string AttentionColour(const std::string& a) {
  if (a == "regular") return "#4c9a5b";
  if (a == "low") return "#d0573f";
  if (a == "insufficient") return "#b0b0b0";
  return "#ffffff";
}

std::string CaseAnchor(size_t i) { return fmt::format("case-{}", i + 1); }

// Fig. 7 of the paper: per case, the vehicle/pedestrian mix, vehicles in FV/PV, pedestrians in
// FV/PV; ordered by scenario then attention; scenario shading; labels below.
std::string CaseBreakdown(const std::vector<CaseRow>& cases, const std::vector<size_t>& order) {
  const double col_w = 36, left = 50, top = 20, plot_h = 220;
  const double width = left + col_w * static_cast<double>(order.size()) + 20;
  Svg svg(width, top + plot_h + 80, "fig fig-breakdown");
  const Scale y{0, 1, top + plot_h, top};
  for (size_t k = 0; k < order.size(); ++k) {
    const CaseRow& c = cases[order[k]];
    const double x = left + col_w * static_cast<double>(k);
    const std::string scen = c.str("scenario");
    svg.Raw(fmt::format(
        R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="{}" fill-opacity="0.15"/>)",
        x, top, col_w, plot_h,
        scen == "I"    ? "#8e6bbf"
        : scen == "II" ? "#e2c044"
                       : "#cccccc"));
    const std::string tip = fmt::format(
        "{}: {} vehicles, {} pedestrians with head data; vehicles FV {} PV {}; pedestrians FV {} "
        "PV {}; scenario {}; attention {}",
        c.str("case_id"), c.str("n_vehicle"), c.str("n_pedestrian"), Pct(c.num("fv_vehicle")),
        Pct(c.num("pv_vehicle")), Pct(c.num("fv_pedestrian")), Pct(c.num("pv_pedestrian")),
        scen.empty() ? "-" : scen, c.str("attention"));
    const double bw = 9;
    // Bar 1: vehicle share (dark) and pedestrian share (light).
    const double vs = std::isnan(c.num("vehicle_share")) ? 0 : c.num("vehicle_share");
    svg.Rect(x + 3, y(vs), bw, y(0) - y(vs), "#555555", tip);
    svg.Rect(x + 3, y(1), bw, y(vs) - y(1), "#bbbbbb", tip);
    // Bar 2: vehicles in FV (blue) and PV (orange), stacked.
    const double fvv = c.num("fv_vehicle"), pvv = c.num("pv_vehicle");
    svg.Rect(x + 3 + bw + 1, y(fvv), bw, y(0) - y(fvv), "#3b73c4", tip);
    svg.Rect(x + 3 + bw + 1, y(fvv + pvv), bw, y(fvv) - y(fvv + pvv), "#f08c2e", tip);
    // Bar 3: pedestrians in FV (green) and PV (red).
    const double fvp = c.num("fv_pedestrian"), pvp = c.num("pv_pedestrian");
    svg.Rect(x + 3 + 2 * (bw + 1), y(fvp), bw, y(0) - y(fvp), "#3f9b4f", tip);
    svg.Rect(x + 3 + 2 * (bw + 1), y(fvp + pvp), bw, y(fvp) - y(fvp + pvp), "#d0473c", tip);
    svg.Raw(fmt::format(R"(<a href="#{}">)", CaseAnchor(order[k])));
    svg.Text(x + col_w / 2, top + plot_h + 14, fmt::format("({})", order[k] + 1), "middle", 10);
    svg.Raw("</a>");
    svg.Text(x + col_w / 2, top + plot_h + 28, c.str("lap") + c.str("driver"), "middle", 10);
    svg.Text(x + col_w / 2, top + plot_h + 42,
             c.str("attention") == "regular" ? "reg"
             : c.str("attention") == "low"   ? "low"
                                             : "ins",
             "middle", 10, AttentionColour(c.str("attention")));
  }
  svg.Axes(Scale{0, 100, left, width - 20}, Scale{0, 100, top + plot_h, top}, "", "%", false);
  return svg.str();
}

struct EgoAt {
  const std::vector<EgoPose>* ego;
  EgoPose operator()(double t) const { return InterpolateEgo(*ego, t); }
};

// Fig. 3 / 8c: top-down view of one case in the map frame.
std::string TopDown(const attention::CaseResult& cr, const Drive& drive,
                    const attention::ConditionedHead& head, size_t max_points) {
  const EgoAt ego_at{&drive.ego};
  std::vector<Vec2> path;
  for (const EgoPose& e : drive.ego) {
    if (e.t >= cr.c.t_start && e.t <= cr.c.t_end) path.push_back({e.x_m, e.y_m});
  }
  struct Mark {
    Vec2 p;
    double t;
    ObjectClass cls;
    attention::GazeZone zone;
  };
  std::vector<Mark> marks;
  for (const auto& d : cr.detections) {
    if (!d.in_roi) continue;
    marks.push_back({MapFromVehicle(ego_at(d.t), {d.x_m, d.y_m}), d.t, d.cls, d.zone});
  }
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto grow = [&](Vec2 p) {
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y);
    y1 = std::max(y1, p.y);
  };
  for (const Vec2& p : path) grow(p);
  for (const Mark& m : marks) grow(m.p);
  if (x0 > x1) return {};
  const double pad = 5, span = std::max({x1 - x0, y1 - y0, 10.0}) + 2 * pad;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const double size = 420, left = 50, top = 10, plot = size - 60;
  Svg svg(size, size, "fig fig-topdown");
  const Scale sx{cx - span / 2, cx + span / 2, left, left + plot};
  const Scale sy{cy - span / 2, cy + span / 2, top + plot, top};
  std::vector<std::pair<double, double>> pl;
  for (const Vec2& p : path) pl.emplace_back(sx(p.x), sy(p.y));
  svg.Polyline(Decimate(pl, max_points), "#2d8a3e", 2.5, "ego path");
  const double t0 = cr.c.t_start, dt = std::max(1e-9, cr.c.t_end - cr.c.t_start);
  size_t stride = std::max<size_t>(1, marks.size() / max_points + 1);
  for (size_t i = 0; i < marks.size(); i += stride) {
    const Mark& m = marks[i];
    const std::string col = TimeColour((m.t - t0) / dt);
    const std::string letter = m.cls == ObjectClass::kVehicle ? "V" : "P";
    svg.Raw(fmt::format(
        R"(<text x="{:.1f}" y="{:.1f}" font-size="9" text-anchor="middle" fill="{}" font-weight="{}">{}<title>{} at t+{:.1f} s, {}</title></text>)",
        sx(m.p.x), sy(m.p.y) + 3, col,
        m.zone == attention::GazeZone::kNotObserved ? "normal" : "bold", letter,
        ObjectClassName(m.cls), m.t - t0, attention::GazeZoneName(m.zone)));
  }
  // Head direction every 2 s along the path, and FV/PV cones at three moments.
  for (double t = t0; t <= cr.c.t_end; t += 2.0) {
    const auto yaw = head.YawAt(t);
    if (!yaw) continue;
    const EgoPose e = ego_at(t);
    const double a = e.heading_rad + *yaw;
    svg.Line(sx(e.x_m), sy(e.y_m), sx(e.x_m + 6 * std::cos(a)), sy(e.y_m + 6 * std::sin(a)),
             "#c0392b", 1.5, true,
             fmt::format("head at t+{:.1f} s: {:.0f} deg", t - t0, RadToDeg(*yaw)));
  }
  for (double f : {0.2, 0.5, 0.8}) {
    const double t = t0 + f * dt;
    const auto yaw = head.YawAt(t);
    if (!yaw) continue;
    const EgoPose e = ego_at(t);
    for (const auto& [half, col, op] :
         {std::tuple{10.0, "#f08c2e", 0.15}, std::tuple{5.0, "#3b73c4", 0.25}}) {
      std::vector<std::pair<double, double>> cone = {{sx(e.x_m), sy(e.y_m)}};
      for (double s : {-1.0, 1.0}) {
        const double a = e.heading_rad + *yaw + s * DegToRad(half);
        cone.emplace_back(sx(e.x_m + 15 * std::cos(a)), sy(e.y_m + 15 * std::sin(a)));
      }
      svg.Polygon(cone, col, op);
    }
  }
  svg.Axes(sx, sy, "map x (m)", "map y (m)");
  return svg.str();
}

// Fig. 8d: the FV/PV band around the head yaw against each detection's bearing interval.
std::string Angles(const attention::CaseResult& cr, const attention::ConditionedHead& head,
                   size_t max_points) {
  const double t0 = cr.c.t_start, t1 = cr.c.t_end;
  const double width = 760, height = 300, left = 55, right = 15, top = 10, bottom = 45;
  Svg svg(width, height, "fig fig-angles");
  const Scale sx{0, std::max(1.0, t1 - t0), left, width - right};
  const Scale sy{-60, 60, height - bottom, top};
  std::vector<std::pair<double, double>> yaw;
  for (size_t i = 0; i < head.t.size(); ++i) {
    if (head.t[i] >= t0 && head.t[i] <= t1) {
      yaw.emplace_back(head.t[i] - t0, std::clamp(RadToDeg(head.yaw_rad[i]), -60.0, 60.0));
    }
  }
  yaw = Decimate(yaw, max_points);
  for (const auto& [band, col, op] :
       {std::tuple{10.0, "#f08c2e", 0.18}, std::tuple{5.0, "#3b73c4", 0.3}}) {
    std::vector<std::pair<double, double>> poly;
    for (const auto& [t, y] : yaw) poly.emplace_back(sx(t), sy(std::min(60.0, y + band)));
    for (auto it = yaw.rbegin(); it != yaw.rend(); ++it) {
      poly.emplace_back(sx(it->first), sy(std::max(-60.0, it->second - band)));
    }
    svg.Polygon(poly, col, op);
  }
  std::vector<std::pair<double, double>> line;
  for (const auto& [t, y] : yaw) line.emplace_back(sx(t), sy(y));
  svg.Polyline(line, "#c0392b", 1.2, "head yaw (conditioned)");
  size_t stride = std::max<size_t>(1, cr.detections.size() / max_points + 1);
  for (size_t i = 0; i < cr.detections.size(); i += stride) {
    const auto& d = cr.detections[i];
    if (!d.in_roi) continue;
    const double b = RadToDeg(d.angles.bearing_rad), h = RadToDeg(d.angles.half_width_rad);
    const std::string col = d.zone == attention::GazeZone::kFocus        ? "#2d7a3a"
                            : d.zone == attention::GazeZone::kPeripheral ? "#e08a1e"
                                                                         : "#888888";
    svg.Line(sx(d.t - t0), sy(std::clamp(b - h, -60.0, 60.0)), sx(d.t - t0),
             sy(std::clamp(b + h, -60.0, 60.0)), col,
             d.zone == attention::GazeZone::kNotObserved ? 1.0 : 2.0, true,
             fmt::format("{} {} at t+{:.1f} s: bearing {:.1f} deg, {}", ObjectClassName(d.cls),
                         d.id, d.t - t0, b, attention::GazeZoneName(d.zone)));
  }
  svg.Axes(sx, sy, "time in case (s)", "angle, left positive (deg)");
  return svg.str();
}

// Fig. 5: raw yaw, conditioned yaw, removed outliers and gaps without head data.
std::string HeadConditioning(const Drive& drive, const attention::ConditionedHead& head,
                             const attention::HeadConditioningOptions& ho, size_t max_points) {
  if (drive.head.empty()) return {};
  const double t0 = drive.head.front().t, t1 = drive.head.back().t;
  const double width = 760, height = 260, left = 55, right = 15, top = 10, bottom = 45;
  Svg svg(width, height, "fig fig-head");
  const Scale sx{0, std::max(1.0, t1 - t0), left, width - right};
  const Scale sy{-90, 90, height - bottom, top};
  // Gaps: no head data between conditioned samples farther apart than max_gap_s.
  for (size_t i = 1; i < head.t.size(); ++i) {
    if (head.t[i] - head.t[i - 1] > ho.max_gap_s) {
      svg.Rect(sx(head.t[i - 1] - t0), top, sx(head.t[i] - t0) - sx(head.t[i - 1] - t0),
               height - top - bottom, "#999999", "no head data", 0.25);
    }
  }
  std::vector<std::pair<double, double>> raw;
  std::vector<std::pair<double, double>> outliers;
  size_t k = 0;
  for (const HeadSample& h : drive.head) {
    if (!attention::KeptByStep1(h, ho)) continue;
    raw.emplace_back(h.t - t0, std::clamp(h.yaw_deg, -90.0, 90.0));
    while (k < head.t.size() && head.t[k] < h.t) ++k;
    if (k >= head.t.size() || head.t[k] != h.t) outliers.emplace_back(h.t - t0, h.yaw_deg);
  }
  std::vector<std::pair<double, double>> rl;
  for (const auto& [t, y] : Decimate(raw, max_points)) rl.emplace_back(sx(t), sy(y));
  svg.Polyline(rl, "#7aa6d8", 1.0, "raw yaw");
  std::vector<std::pair<double, double>> cl, cond;
  for (size_t i = 0; i < head.t.size(); ++i)
    cond.emplace_back(head.t[i] - t0, RadToDeg(head.yaw_rad[i]));
  for (const auto& [t, y] : Decimate(cond, max_points)) cl.emplace_back(sx(t), sy(y));
  svg.Polyline(cl, "#e67e22", 1.2, "conditioned yaw");
  const size_t stride = std::max<size_t>(1, outliers.size() / 400 + 1);
  for (size_t i = 0; i < outliers.size(); i += stride) {
    svg.Circle(sx(outliers[i].first), sy(std::clamp(outliers[i].second, -90.0, 90.0)), 2.2,
               "#c0392b", fmt::format("outlier removed: {:.1f} deg", outliers[i].second));
  }
  svg.Axes(sx, sy, "time in drive (s)", "head yaw (deg)");
  return svg.str();
}

// Fig. 1 / 6: the ego path in the map frame with the site polygons.
std::string Route(const std::vector<const Drive*>& drives, const std::vector<Site>& sites,
                  size_t max_points) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto grow = [&](double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  };
  for (const Drive* d : drives) {
    for (const EgoPose& e : d->ego) grow(e.x_m, e.y_m);
  }
  for (const Site& s : sites) {
    for (const auto& r : s.rings) {
      for (const Vec2& v : r.vertices) grow(v.x, v.y);
    }
  }
  if (x0 > x1) return {};
  const double span = std::max({x1 - x0, y1 - y0, 10.0}) * 1.05;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const double size = 460, left = 55, top = 10, plot = size - 65;
  Svg svg(size, size, "fig fig-route");
  const Scale sx{cx - span / 2, cx + span / 2, left, left + plot};
  const Scale sy{cy - span / 2, cy + span / 2, top + plot, top};
  for (const Site& s : sites) {
    for (const auto& r : s.rings) {
      std::vector<std::pair<double, double>> poly;
      for (const Vec2& v : r.vertices) poly.emplace_back(sx(v.x), sy(v.y));
      svg.Polygon(poly, "#e2c044", 0.35, "#a08010");
    }
    if (!s.rings.empty() && !s.rings[0].vertices.empty()) {
      svg.Text(sx(s.rings[0].vertices[0].x), sy(s.rings[0].vertices[0].y) - 4, s.name, "start", 11,
               "#705a00", true);
    }
  }
  const char* colours[] = {"#1f77b4", "#2ca02c", "#9467bd", "#8c564b",
                           "#e377c2", "#17becf", "#7f7f7f"};
  for (size_t i = 0; i < drives.size(); ++i) {
    std::vector<std::pair<double, double>> pts;
    for (const EgoPose& e : drives[i]->ego) pts.emplace_back(e.x_m, e.y_m);
    // Decimate by stride: the path is 2-D.
    const size_t stride = std::max<size_t>(1, pts.size() / max_points + 1);
    std::vector<std::pair<double, double>> pl;
    for (size_t k = 0; k < pts.size(); k += stride)
      pl.emplace_back(sx(pts[k].first), sy(pts[k].second));
    svg.Polyline(pl, colours[i % 7], 1.5, drives[i]->meta.drive);
  }
  svg.Axes(sx, sy, "map x (m)", "map y (m)");
  return svg.str();
}

std::string Css() {
  return R"(<style>
body{font-family:sans-serif;margin:24px auto;max-width:1100px;color:#222;line-height:1.4}
h1{font-size:22px}h2{font-size:18px;margin-top:32px;border-bottom:1px solid #ccc}
h3{font-size:15px;margin-top:22px}
table{border-collapse:collapse;font-size:12px;margin:8px 0}
td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}
.att-regular{background:#cfe8d4}.att-low{background:#f6cdc4}.att-insufficient{background:#e4e4e4}
.scroll{overflow-x:auto}.note{color:#666;font-size:12px}
svg.fig{display:block;margin:6px 0;background:#fff}
.legend span{display:inline-block;margin-right:14px;font-size:12px}
.sw{display:inline-block;width:12px;height:12px;vertical-align:middle;margin-right:4px}
@media print{.scroll{overflow:visible}h2{page-break-before:auto}section.case{page-break-inside:avoid}}
</style>)";
}

Status WriteFile(const fs::path& p, const std::string& content) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << content;
  out.close();
  if (!out) return IoError(p.string() + ": write failed");
  return Status::Ok();
}

}  // namespace

std::string ReportOptions::Validate() const {
  if (max_points < 10) return "max_points must be >= 10";
  return {};
}

Result<ReportSummary> WriteHtmlReport(const std::string& analysis_dir,
                                      const std::vector<std::string>& drive_dirs_given,
                                      const std::string& out_html, const ReportOptions& options) {
  if (auto e = options.Validate(); !e.empty()) return InvalidInput("report: " + e);
  const fs::path dir(analysis_dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return IoError(fmt::format("{}: not an analysis folder (no such directory)", analysis_dir));
  }
  for (const char* f : {"cases.csv", "drivers.csv", "model.json"}) {
    if (!fs::exists(dir / f, ec)) {
      bool partial = false;
      for (const auto& e : fs::directory_iterator(dir, ec)) {
        if (e.path().filename().string().rfind(std::string(".") + f + ".tmp", 0) == 0)
          partial = true;
      }
      return InvalidInput(fmt::format("{}: not a complete heed analysis folder: {} is missing{}",
                                      analysis_dir, f,
                                      partial ? " (a half-written analysis was interrupted)" : ""));
    }
  }
  auto cases = ReadCases((dir / "cases.csv").string());
  if (!cases) return cases.status();
  std::string model_text;
  {
    std::ifstream in(dir / "model.json");
    std::stringstream ss;
    ss << in.rdbuf();
    model_text = ss.str();
  }
  nlohmann::json model;
  try {
    model = nlohmann::json::parse(model_text);
  } catch (const nlohmann::json::parse_error& e) {
    return InvalidInput(
        fmt::format("{}: malformed JSON at byte {}", (dir / "model.json").string(), e.byte));
  }
  // Drives and sites: as analysed, unless given.
  std::vector<std::string> drive_dirs = drive_dirs_given;
  std::string sites_path;
  std::string method = "paper";
  if (fs::exists(dir / "analysis.json", ec)) {
    try {
      std::ifstream in(dir / "analysis.json");
      const auto a = nlohmann::json::parse(in);
      if (drive_dirs.empty()) drive_dirs = a.at("drives").get<std::vector<std::string>>();
      sites_path = a.value("sites", "");
      method = a.value("method", "paper");
    } catch (const std::exception& e) {
      return InvalidInput(
          fmt::format("{}: malformed: {}", (dir / "analysis.json").string(), e.what()));
    }
  }
  std::vector<Site> sites;
  if (!sites_path.empty()) {
    auto s = io::ReadSitesGeoJson(sites_path);
    if (!s) return s.status();
    sites = std::move(*s);
  }
  // Recompute the per-detection gaze of each drive for the time-series figures.
  attention::AnalysisOptions ao;
  ao.keep_detections = true;
  std::vector<Drive> drives;
  std::vector<attention::ConditionedHead> heads;
  std::map<std::string, std::pair<size_t, attention::CaseResult>> case_detail;  // id -> drive, case
  for (const std::string& d : drive_dirs) {
    auto drive = io::ReadDriveFolder(d);
    if (!drive) return drive.status();
    heads.push_back(attention::ConditionHeadYaw(drive->head, ao.head));
    auto a = attention::AnalyzeDrive(*drive, heads.back(), sites, ao);
    for (auto& c : a.cases) {
      const std::string id = c.c.id;
      case_detail[id] = {drives.size(), std::move(c)};
    }
    drives.push_back(std::move(*drive));
  }
  // Case order of the breakdown: scenario I, II, none; then regular, low, insufficient.
  std::vector<size_t> order(cases->size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto rank_s = [](const std::string& s) { return s == "I" ? 0 : s == "II" ? 1 : 2; };
  auto rank_a = [](const std::string& a) { return a == "regular" ? 0 : a == "low" ? 1 : 2; };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const auto& ca = (*cases)[a];
    const auto& cb = (*cases)[b];
    const int sa = rank_s(ca.str("scenario")), sb = rank_s(cb.str("scenario"));
    if (sa != sb) return sa < sb;
    return rank_a(ca.str("attention")) < rank_a(cb.str("attention"));
  });

  // Figures, each also as a standalone SVG.
  const fs::path html_path(out_html);
  const std::string stem = html_path.stem().string();
  const fs::path fig_dir = html_path.parent_path() / (stem + "_figures");
  const fs::path tmp_dir = html_path.parent_path() / ("." + stem + "_figures.tmp");
  fs::remove_all(tmp_dir, ec);  // a killed run's leftover
  fs::create_directories(tmp_dir, ec);
  if (ec) return IoError(fmt::format("{}: cannot create ({})", tmp_dir.string(), ec.message()));
  const fs::path tmp_html =
      html_path.parent_path() / ("." + html_path.filename().string() + ".tmp");
  // On any failure (a full disk) the temporaries go: nothing half-written stays behind.
  struct RemoveUnlessCommitted {
    const fs::path &dir, &html;
    bool committed = false;
    ~RemoveUnlessCommitted() {
      if (committed) return;
      std::error_code ignore;
      fs::remove_all(dir, ignore);
      fs::remove(html, ignore);
    }
  } temporaries{tmp_dir, tmp_html};
  ReportSummary summary;
  summary.cases = cases->size();
  summary.drives = drives.size();
  auto figure = [&](const std::string& name, const std::string& svg) -> Result<std::string> {
    if (svg.empty()) return std::string();
    HEED_RETURN_IF_ERROR(
        WriteFile(tmp_dir / (name + ".svg"), "<?xml version=\"1.0\"?>\n" + svg + "\n"));
    ++summary.figures;
    return fmt::format(
        R"(<figure id="fig-{}">{}<figcaption class="note"><a href="{}_figures/{}.svg">{}.svg</a></figcaption></figure>)",
        name, svg, stem, name, name);
  };

  std::string h;
  h.reserve(1 << 20);
  h += "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>heed report</title>";
  h += Css();
  h += "</head><body>";
  size_t n_regular = 0, n_low = 0, n_insufficient = 0;
  for (const auto& c : *cases) {
    const std::string& a = c.str("attention");
    n_regular += a == "regular";
    n_low += a == "low";
    n_insufficient += a == "insufficient";
  }
  h += fmt::format(
      "<h1>heed: safety driver attention</h1><p>{} cases ({} regular, {} low, {} "
      "insufficient) from <code>{}</code>, method <b>{}</b>. Hover over a mark for "
      "its numbers; the case numbers link to each case's figures.</p>",
      cases->size(), n_regular, n_low, n_insufficient, XmlEscape(analysis_dir), XmlEscape(method));

  // 1. Case breakdown.
  h += "<h2>Case breakdown</h2><p class=\"legend\"><span><i class=\"sw\" "
       "style=\"background:#555\"></i>vehicles</span><span><i class=\"sw\" "
       "style=\"background:#bbb\"></i>pedestrians</span><span><i class=\"sw\" "
       "style=\"background:#3b73c4\"></i>vehicles in FV</span><span><i class=\"sw\" "
       "style=\"background:#f08c2e\"></i>vehicles in PV</span><span><i class=\"sw\" "
       "style=\"background:#3f9b4f\"></i>pedestrians in FV</span><span><i class=\"sw\" "
       "style=\"background:#d0473c\"></i>pedestrians in PV</span><span><i class=\"sw\" "
       "style=\"background:#8e6bbf;opacity:.4\"></i>Scenario I</span><span><i class=\"sw\" "
       "style=\"background:#e2c044;opacity:.5\"></i>Scenario II</span></p><div class=\"scroll\">";
  auto f1 = figure("case-breakdown", CaseBreakdown(*cases, order));
  if (!f1) return f1.status();
  h += *f1 + "</div>";

  // 2. Driver x lap table.
  {
    auto r = CsvReader::Open((dir / "drivers.csv").string());
    if (!r) return r.status();
    h += "<h2>Attention per driver and lap (the paper's Table II)</h2><table "
         "id=\"drivers\"><thead><tr>";
    for (const auto& col : (*r)->header()) h += "<th class=\"l\">" + XmlEscape(col) + "</th>";
    h += "</tr></thead><tbody>";
    while ((*r)->Next()) {
      h += "<tr>";
      for (size_t k = 0; k < (*r)->num_fields(); ++k) {
        const std::string v((*r)->Field(static_cast<int>(k)));
        h += k == 0 ? "<th class=\"l\">" + XmlEscape(v) + "</th>"
                    : fmt::format("<td class=\"l att-{}\">{}</td>", XmlEscape(v),
                                  v.empty() ? "-" : XmlEscape(v));
      }
      h += "</tr>";
    }
    if (!(*r)->status().ok()) return (*r)->status();
    h += "</tbody></table>";
  }

  // 6. Route and sites.
  if (!drives.empty()) {
    std::vector<const Drive*> dp;
    for (const auto& d : drives) dp.push_back(&d);
    h += "<h2>Route and sites</h2>";
    auto f = figure("route", Route(dp, sites, options.max_points));
    if (!f) return f.status();
    h += *f;
    // 3. Head-yaw conditioning per drive.
    h += "<h2>Head-yaw conditioning</h2><p class=\"note\">Raw yaw (blue), conditioned (orange), "
         "removed outliers (red), no head data (grey).</p>";
    for (size_t i = 0; i < drives.size(); ++i) {
      h += "<h3>" + XmlEscape(drives[i].meta.drive) + " (driver " +
           XmlEscape(drives[i].meta.driver) + ")</h3>";
      auto fh = figure(fmt::format("head-{}", i + 1),
                       HeadConditioning(drives[i], heads[i], ao.head, options.max_points));
      if (!fh) return fh.status();
      h += *fh;
    }
  } else {
    h += "<p class=\"note\">No drive folders: the time-series figures need the drives "
         "(analysis.json or --drives).</p>";
  }

  // 4 + 5. Per case.
  h += "<h2>Cases</h2>";
  for (size_t i = 0; i < cases->size(); ++i) {
    const CaseRow& c = (*cases)[i];
    h += fmt::format("<section class=\"case\" id=\"{}\"><h3>({}) {} — {}</h3>", CaseAnchor(i),
                     i + 1, XmlEscape(c.str("case_id")), XmlEscape(c.str("attention")));
    h += fmt::format(
        "<table><tr><th>vehicles</th><td>{}</td><th>pedestrians</th><td>{}</td><th>veh. "
        "FV</th><td>{}</td><th>veh. PV</th><td>{}</td><th>ped. FV</th><td>{}</td><th>ped. "
        "PV</th><td>{}</td><th>scenario</th><td>{}</td><th>head "
        "coverage</th><td>{}</td></tr></table>",
        c.str("n_vehicle"), c.str("n_pedestrian"), Pct(c.num("fv_vehicle")),
        Pct(c.num("pv_vehicle")), Pct(c.num("fv_pedestrian")), Pct(c.num("pv_pedestrian")),
        c.str("scenario").empty() ? "-" : c.str("scenario"), Pct(c.num("head_coverage")));
    const auto it = case_detail.find(c.str("case_id"));
    if (it != case_detail.end() && i < options.max_case_figures) {
      const Drive& d = drives[it->second.first];
      const auto& head = heads[it->second.first];
      auto ft = figure(fmt::format("case-{}-topdown", i + 1),
                       TopDown(it->second.second, d, head, options.max_points));
      if (!ft) return ft.status();
      auto fa = figure(fmt::format("case-{}-angles", i + 1),
                       Angles(it->second.second, head, options.max_points));
      if (!fa) return fa.status();
      h += "<div class=\"scroll\">" + *ft + *fa + "</div>";
    } else if (it != case_detail.end()) {
      h += "<p class=\"note\">Figures for the first " + std::to_string(options.max_case_figures) +
           " cases only.</p>";
    }
    h += "</section>";
  }

  // 7. The numbers and the model.
  h += "<h2>The numbers</h2><div class=\"scroll\"><table id=\"cases\"><thead><tr><th>#</th>";
  for (const char* col : kCaseColumns) h += std::string("<th class=\"l\">") + col + "</th>";
  h += "</tr></thead><tbody>";
  for (size_t i = 0; i < cases->size(); ++i) {
    h += fmt::format("<tr><td><a href=\"#{}\">{}</a></td>", CaseAnchor(i), i + 1);
    for (const char* col : kCaseColumns)
      h += "<td class=\"l\">" + XmlEscape((*cases)[i].str(col)) + "</td>";
    h += "</tr>";
  }
  h += "</tbody></table></div><h2>Model</h2><table id=\"model\"><tr><th "
       "class=\"l\">classifier</th><th class=\"l\">features</th><th class=\"l\">centroid 0</th><th "
       "class=\"l\">centroid 1</th><th class=\"l\">labels</th><th class=\"l\">sizes</th></tr>";
  if (model.contains("classifiers") && model["classifiers"].is_object()) {
    for (const auto& [name, c] : model["classifiers"].items()) {
      h += fmt::format(
          "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td "
          "class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>",
          XmlEscape(name), XmlEscape(c.value("features", nlohmann::json::array()).dump()),
          XmlEscape(c["centroids"][0].dump()), XmlEscape(c["centroids"][1].dump()),
          XmlEscape(c.value("labels", nlohmann::json::array()).dump()),
          XmlEscape(c.value("sizes", nlohmann::json::array()).dump()));
    }
  }
  h += "</table><p class=\"note\">Written by heed report.</p></body></html>\n";

  // All or nothing: the figures folder and the page are renamed into place at the end. A
  // previous figures folder is swapped with the new one in one step (never absent in between:
  // a kill there leaves the old or the new one), then removed.
  HEED_RETURN_IF_ERROR(WriteFile(tmp_html, h));
  if (renameat2(AT_FDCWD, tmp_dir.c_str(), AT_FDCWD, fig_dir.c_str(), RENAME_EXCHANGE) != 0) {
    fs::remove_all(fig_dir, ec);  // no previous folder (or a filesystem without the exchange)
    fs::rename(tmp_dir, fig_dir, ec);
    if (ec)
      return IoError(
          fmt::format("{}: cannot rename into place ({})", fig_dir.string(), ec.message()));
  }
  fs::rename(tmp_html, html_path, ec);
  if (ec) return IoError(fmt::format("{}: cannot rename into place ({})", out_html, ec.message()));
  temporaries.committed = true;
  fs::remove_all(tmp_dir, ec);  // the previous figures, after the exchange
  summary.bytes = h.size();
  summary.figures_dir = fig_dir.string();
  return summary;
}

}  // namespace heed::report
