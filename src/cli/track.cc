#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/core/angles.h"
#include "heed/core/csv.h"
#include "heed/core/drive.h"
#include "heed/io/drive_folder.h"
#include "heed/io/output_dir.h"
#include "heed/tracking/config.h"
#include "heed/tracking/gmphd.h"
#include "heed/tracking/track_detections.h"

namespace heed::cli {
namespace {

struct Row {
  double t;
  int cls;  // 0 vehicle, 1 pedestrian, 2 cyclist
  double x, y;
};

Result<std::vector<Row>> ReadDetections(const std::string& path, size_t* unknown) {
  auto r = CsvReader::Open(path);
  if (!r) return r.status();
  int c[4];
  const char* names[4] = {"t", "class", "x_m", "y_m"};
  for (int i = 0; i < 4; ++i) {
    auto col = (*r)->RequireColumn(names[i]);
    if (!col) return col.status();
    c[i] = *col;
  }
  std::vector<Row> rows;
  while ((*r)->Next()) {
    Row row{};
    auto t = (*r)->Double(c[0]);
    if (!t) return t.status();
    if (!std::isfinite(*t)) return (*r)->RowError(c[0], "time is not finite");
    if (!rows.empty() && *t < rows.back().t) {
      return (*r)->RowError(c[0], "time goes backwards; rows must be sorted by time");
    }
    row.t = *t;
    const ObjectClass cls = ParseObjectClass((*r)->Field(c[1]));
    if (cls == ObjectClass::kUnknown) {
      ++*unknown;
      continue;
    }
    row.cls = cls == ObjectClass::kVehicle ? 0 : cls == ObjectClass::kPedestrian ? 1 : 2;
    auto x = (*r)->Double(c[2]);
    if (!x) return x.status();
    auto y = (*r)->Double(c[3]);
    if (!y) return y.status();
    if (!std::isfinite(*x) || !std::isfinite(*y)) return (*r)->RowError("position is not finite");
    row.x = *x;
    row.y = *y;
    rows.push_back(row);
  }
  if (!(*r)->status().ok()) return (*r)->status();
  if (rows.empty()) return InvalidInput(path + ": no detections of a known class");
  return rows;
}

}  // namespace

void RegisterTrack(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string detections, ego, out, config;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "track",
      "Track detections (t,class,x_m,y_m in the vehicle frame) with one GM-PHD filter per class "
      "and\n"
      "write objects.csv (docs/method.md M2) with track ids. With --ego the filters run in the map "
      "frame.");
  sub->add_option("detections", args->detections, "Detections CSV")->required();
  sub->add_option("--ego", args->ego, "ego.csv of the drive (map-frame poses)");
  sub->add_option("--out", args->out, "objects.csv to write (- : stdout)")->required();
  sub->add_option("--config", args->config,
                  "YAML with class-specific filter parameters (vehicle, pedestrian, cyclist)");
  sub->add_flag("-q,--quiet", args->quiet, "No summary");
  ctx.runs.emplace_back(sub, [args]() {
    io::InputFiles inputs;
    for (const std::string* in : {&args->detections, &args->ego, &args->config}) inputs.Add(*in);
    if (const Status st = inputs.CheckOutput(args->out, "--out"); !st.ok()) return ReportError(st);
    size_t unknown = 0;
    auto rows = ReadDetections(args->detections, &unknown);
    if (!rows) return ReportError(rows.status());
    std::vector<EgoPose> ego;
    if (!args->ego.empty()) {
      auto e = io::ReadEgoCsv(args->ego);
      if (!e) return ReportError(e.status());
      ego = std::move(*e);
    }
    tracking::TrackerConfig config = tracking::TrackerConfig::Defaults();
    if (!args->config.empty()) {
      auto c = tracking::LoadTrackerConfig(args->config);
      if (!c) return ReportError(c.status());
      config = *c;
    }
    std::vector<Detection> detections;
    detections.reserve(rows->size());
    static constexpr ObjectClass kClasses[3] = {ObjectClass::kVehicle, ObjectClass::kPedestrian,
                                                ObjectClass::kCyclist};
    for (const Row& r : *rows) {
      Detection d;
      d.t = r.t;
      d.cls = kClasses[r.cls];
      d.x_m = r.x;
      d.y_m = r.y;
      detections.push_back(d);
    }
    const tracking::TrackedDetections tracked =
        tracking::TrackDetections(detections, ego, config);
    std::string out = "t,id,class,x_m,y_m\n";
    for (const Detection& d : tracked.states) {
      out += fmt::format("{:.6f},{},{},{:.3f},{:.3f}\n", d.t, d.id, ObjectClassName(d.cls), d.x_m,
                         d.y_m);
    }
    const size_t n_states = tracked.states.size(), scans = tracked.scans;
    if (const Status st = io::WriteOutput(args->out, out); !st.ok()) return ReportError(st);
    if (!args->quiet) {
      fmt::print(
          SummaryStream({args->out}), "{} scans, {} detections ({} of unknown class ignored) -> {} tracked states, {} "
          "track ids in {}\n",
          scans, rows->size(), unknown, n_states, tracked.track_ids, args->out);
    }
    return 0;
  });
}

}  // namespace heed::cli
