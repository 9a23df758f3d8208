#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "heed/cli/cli.h"
#include "heed/cli/recording.h"
#include "heed/io/drive_folder.h"
#include "heed/io/model_json.h"
#include "heed/io/output_dir.h"
#include "heed/pipeline/analyze_folder.h"
#include "heed/recording/recording.h"

namespace heed::cli {

Result<AnalyzeReport> RunAnalysis(const AnalyzeRequest& req) {
  auto log = [&](const std::string& msg) {
    if (!req.quiet) fmt::print(stderr, "{}\n", msg);
  };
  // HEED_TIMING=1 prints the wall time of each stage on stderr (for benchmarks).
  const bool timing = std::getenv("HEED_TIMING") != nullptr;
  const auto t_begin = std::chrono::steady_clock::now();
  auto stage = [&](const char* what) {
    if (!timing) return;
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_begin)
            .count();
    fmt::print(stderr, "timing: {:8.2f} ms  {}\n", ms, what);
  };
  if (req.drive_dirs.empty()) return InvalidInput("analyze: no drive folder given");
  if (req.out_dir.empty()) return InvalidInput("analyze: --out is required");
  // OUT_DIR staged beside it and swapped in at the end; a previous analysis there (any of
  // these files) is replaced in one step. No input may be among what it replaces.
  io::StagedDir out(req.out_dir, {"cases.csv", "drivers.csv", "model.json", "detections.csv",
                                  "cases_evidence.csv", "objects_attention.csv", "analysis.json"});
  {
    io::InputFiles inputs;
    for (const auto& d : req.drive_dirs) {
      if (recording::IsRecordingPath(d)) {
        inputs.Add(d, true);
      } else {
        inputs.AddFiles(d, {"head.csv", "objects.csv", "ego.csv", "drive.yaml"});
      }
    }
    for (const std::string& in : {req.topics_path, req.sites_path, req.model_path}) {
      inputs.Add(in);
    }
    out.Protect(std::move(inputs));
    HEED_RETURN_IF_ERROR(out.CheckInputs());
  }
  if (!out.symlink_target().empty()) {
    log(fmt::format("heed analyze: --out {} is a symlink: writing to {}", req.out_dir,
                    out.symlink_target()));
  }
  attention::AnalysisOptions options = req.options;
  options.kmeans.seed = req.seed;
  options.keep_detections = req.write_detections;
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("analyze: options: " + e);
  }
  std::vector<Site> sites;
  if (!req.sites_path.empty()) {
    auto s = io::ReadSitesGeoJson(req.sites_path);
    if (!s) return s.status();
    sites = std::move(*s);
  }
  std::optional<attention::CascadeModel> model;
  if (!req.model_path.empty()) {
    auto m = io::ReadModelJson(req.model_path);
    if (!m) return m.status();
    model = std::move(*m);
  }
  AnalyzeReport report;
  // Recordings among the drives (M10): read with the topic map, analysed in memory.
  std::optional<ingest::TopicMap> topic_map;
  bool any_recording = false;
  for (const auto& d : req.drive_dirs) any_recording = any_recording || recording::IsRecordingPath(d);
  if (any_recording) {
    if (req.topics_path.empty()) {
      return InvalidInput("analyze: recordings need --topics FILE (the topic map, METHOD.md M10)");
    }
    auto m = ingest::ReadTopicMap(req.topics_path);
    if (!m) return m.status();
    HEED_RETURN_IF_ERROR(InstallImageHeadIfNeeded(*m));
    topic_map = std::move(*m);
  }
  std::set<std::string> drive_names;
  const size_t n = req.drive_dirs.size();
  for (size_t i = 0; i < n; ++i) {
    log(fmt::format("[{}/{}] reading {}", i + 1, n, req.drive_dirs[i]));
    attention::DriveAnalysis a;
    if (recording::IsRecordingPath(req.drive_dirs[i])) {
      auto d = ReadRecordingForAnalysis(req.drive_dirs[i], *topic_map, true, req.quiet);
      if (!d) return d.status();
      for (const auto& w : d->warnings) report.warnings.push_back(w);
      a = attention::AnalyzeDrive(d->drive, sites, options);
    } else {
      auto analyzed = pipeline::AnalyzeDriveFolder(req.drive_dirs[i], sites, options);
      if (!analyzed) return analyzed.status();
      a = std::move(*analyzed);
    }
    stage("drive read and analysed");
    if (!drive_names.insert(a.summary.drive).second) {
      return InvalidInput(
          fmt::format("{}: drive name '{}' is used by another drive folder (set "
                      "'drive' in drive.yaml)",
                      req.drive_dirs[i], a.summary.drive));
    }
    if (a.summary.n_unknown_class_rows > 0) {
      report.warnings.push_back(fmt::format("{}: {} objects.csv row(s) of unknown class ignored",
                                            req.drive_dirs[i], a.summary.n_unknown_class_rows));
    }
    log(fmt::format("[{}/{}] {}: {} head rows ({} invalid, {} outliers), {} detections, {} case(s)",
                    i + 1, n, a.summary.drive, a.summary.n_head_rows, a.summary.n_head_invalid,
                    a.summary.n_head_outliers, a.summary.n_object_rows, a.summary.n_cases));
    report.drives.push_back(a.summary);
    for (auto& c : a.cases) report.cases.push_back(std::move(c));
  }
  if (!sites.empty()) {
    std::set<std::string> used;
    for (const auto& c : report.cases) used.insert(c.c.site);
    if (used.empty()) {
      return InvalidInput(
          fmt::format("{}: no site matches any case (no ego.csv position of any "
                      "lap lies inside a site polygon; check the map frame)",
                      req.sites_path));
    }
    for (const auto& s : sites) {
      if (!used.contains(s.name)) {
        report.warnings.push_back(
            fmt::format("{}: site '{}' matches no case", req.sites_path, s.name));
      }
    }
  }
  if (report.cases.empty()) {
    return InvalidInput("analyze: no case found (no ego.csv sample inside any lap)");
  }
  auto cls = attention::ClassifyCases(report.cases, options, model ? &*model : nullptr);
  if (!cls) return cls.status().WithContext("analyze: cannot classify");
  report.classification = std::move(*cls);
  report.drivers = report::BuildDriverTable(report.cases, report.classification.labels);
  stage("classified");
  size_t eligible = 0;
  for (const auto& l : report.classification.labels) eligible += l.eligible ? 1 : 0;
  HEED_RETURN_IF_ERROR(
      out.Add("cases.csv", report::CasesCsv(report.cases, report.classification.labels)));
  HEED_RETURN_IF_ERROR(out.Add("drivers.csv", report::DriversCsv(report.drivers)));
  HEED_RETURN_IF_ERROR(
      out.Add("model.json", io::ModelToJson(report.classification.model, options, eligible)));
  if (req.write_detections) {
    HEED_RETURN_IF_ERROR(out.Add("detections.csv", report::DetectionsCsv(report.cases)));
  }
  if (options.method == attention::Method::kHeed) {
    HEED_RETURN_IF_ERROR(out.Add("cases_evidence.csv", report::CasesEvidenceCsv(report.cases)));
    HEED_RETURN_IF_ERROR(
        out.Add("objects_attention.csv", report::ObjectsAttentionCsv(report.cases)));
  }
  // What was analysed, so that `heed report` can find the drives and sites again.
  nlohmann::json inputs = {
      {"format", "heed-analysis"},
      {"version", 1},
      {"method", options.method == attention::Method::kHeed ? "heed" : "paper"},
      {"sites",
       req.sites_path.empty() ? std::string() : std::filesystem::absolute(req.sites_path).string()},
      {"drives", nlohmann::json::array()},
      {"topics", req.topics_path.empty() ? std::string()
                                         : std::filesystem::absolute(req.topics_path).string()},
      {"model", req.model_path}};
  for (const auto& d : req.drive_dirs) {
    inputs["drives"].push_back(std::filesystem::absolute(d).string());
  }
  HEED_RETURN_IF_ERROR(out.Add("analysis.json", inputs.dump(2) + "\n"));
  HEED_RETURN_IF_ERROR(out.Commit());
  stage("outputs written");
  for (const auto& w : report.warnings) log("warning: " + w);
  return report;
}

std::string FormatCaseSummary(const AnalyzeReport& r) {
  size_t w = 7;
  for (const auto& c : r.cases) w = std::max(w, c.c.id.size());
  std::string out =
      fmt::format("{:<{}}  {:>5} {:>5}  {:>6} {:>6} {:>6} {:>6}  {:>8}  {}\n", "case", w, "n_veh",
                  "n_ped", "fv_veh", "pv_veh", "fv_ped", "pv_ped", "scenario", "attention");
  for (size_t i = 0; i < r.cases.size(); ++i) {
    const auto& c = r.cases[i];
    const auto& m = c.metrics;
    const auto& l = r.classification.labels[i];
    out += fmt::format("{:<{}}  {:>5} {:>5}  {:>5.1f}% {:>5.1f}% {:>5.1f}% {:>5.1f}%  {:>8}  {}\n",
                       c.c.id, w, m.vehicle.n, m.pedestrian.n, 100 * m.vehicle.fv(),
                       100 * m.vehicle.pv(), 100 * m.pedestrian.fv(), 100 * m.pedestrian.pv(),
                       l.scenario.empty() ? "-" : l.scenario, l.attention);
  }
  return out;
}

}  // namespace heed::cli

#include <memory>

#include "heed/cli/commands.h"

namespace heed::cli {

void RegisterAnalyze(CLI::App& app, CommandContext& ctx) {
  auto req = std::make_shared<AnalyzeRequest>();
  CLI::App* sub = app.add_subcommand(
      "analyze",
      "Analyse drives (folders, or recordings with --topics) with the paper's method (METHOD.md "
      "M3-M8): writes OUT_DIR/cases.csv,\n"
      "OUT_DIR/drivers.csv (the paper's Table II) and OUT_DIR/model.json.");
  sub->add_option("drives", req->drive_dirs,
                  "Drive folders (head.csv, objects.csv, ego.csv, optional drive.yaml) or "
                  "recordings (.bag, .mcap, rosbag2 folders; with --topics)")
      ->required()
      ->check(CLI::ExistingPath);
  sub->add_option("--topics", req->topics_path,
                  "Topic map YAML for the recordings among the drives (METHOD.md M10)");
  sub->add_option("--sites", req->sites_path,
                  "GeoJSON FeatureCollection of site polygons (map frame); default: each lap is "
                  "one case at site 'all'");
  sub->add_option("--out", req->out_dir, "Output folder")->required();
  sub->add_option("--model", req->model_path,
                  "Classify with a saved model.json instead of fitting a new one");
  sub->add_option("--seed", req->seed, "K-Means seed")->capture_default_str();
  sub->add_option_function<std::string>(
         "--method",
         [req](const std::string& m) {
           req->options.method = m == "heed" ? attention::Method::kHeed : attention::Method::kPaper;
         },
         "paper (default): METHOD.md exactly; heed: what the head rests on (fixations "
         "explained by road users' bearing trajectories, the road ahead, nothing, head down; "
         "the head's gain and lag estimated per drive), label-free, split within the study; "
         "adds cases_evidence.csv and objects_attention.csv")
      ->check(CLI::IsMember({"paper", "heed"}));
  sub->add_option("--evidence-threshold", req->options.evidence.regular_threshold,
                  "--method heed: regular when the content score (share of fixation time on road "
                  "users) reaches this; default: the boundary between the two means of the "
                  "study's scores");
  auto& g = req->options.gaze;
  sub->add_option("--fv-half-deg", g.fv_half_deg, "Focus-vision half-width (M5)")
      ->capture_default_str();
  sub->add_option("--pv-outer-deg", g.pv_outer_deg, "Peripheral-vision outer edge (M5)")
      ->capture_default_str();
  sub->add_option("--roi-ahead-m", g.roi_ahead_m, "ROI depth ahead (M4)")->capture_default_str();
  sub->add_option("--roi-side-m", g.roi_side_m, "ROI half-width to each side (M4)")
      ->capture_default_str();
  sub->add_flag(
      "--cyclists-separate", [req](int64_t) { req->options.gaze.cyclists_as_pedestrians = false; },
      "Do not count cyclists with pedestrians");
  sub->add_flag("--detections", req->write_detections,
                "Also write OUT_DIR/detections.csv: every detection of every case with its ROI, "
                "head data and gaze zone");
  sub->add_flag("-q,--quiet", req->quiet, "No progress or summary output");
  ctx.runs.emplace_back(sub, [req]() {
    auto r = RunAnalysis(*req);
    if (!r) return ReportError(r.status());
    if (!req->quiet) {
      size_t eligible = 0;
      for (const auto& l : r->classification.labels) eligible += l.eligible ? 1 : 0;
      fmt::print(
          "{}\n{} case(s), {} eligible, model {}; wrote {}/cases.csv, drivers.csv, "
          "model.json\n",
          report::FormatDriverTable(r->drivers), r->cases.size(), eligible,
          r->classification.fitted ? "fitted" : "applied from " + req->model_path, req->out_dir);
    }
    return 0;
  });
}

}  // namespace heed::cli
