#include <fmt/format.h>

#include <cstdio>
#include <optional>

#include "heed/cli/cli.h"
#include "heed/cli/recording.h"
#include "heed/io/model_json.h"
#include "heed/io/output_dir.h"

namespace heed::cli {

Result<AnalyzeReport> RunAnalysis(const AnalyzeRequest& req) {
  auto log = [&](const std::string& msg) {
    if (!req.quiet) fmt::print(stderr, "{}\n", msg);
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
      if (pipeline::IsRecordingInput(d)) {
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
  pipeline::InputOptions input_options;
  input_options.topics_path = req.topics_path;
  input_options.sites_path = req.sites_path;
  input_options.progress = !req.quiet;
  input_options.mcap = req.limits.mcap;
  input_options.bag = req.limits.bag;
  auto study = pipeline::ReadStudyInputs(input_options, req.drive_dirs);
  if (!study) return study.status();
  std::optional<attention::CascadeModel> model;
  if (!req.model_path.empty()) {
    auto m = io::ReadModelJson(req.model_path);
    if (!m) return m.status();
    model = std::move(*m);
  }
  // The head-pose stage for recordings of driver-camera images: from the vision plugin.
  if (study->topics) HEED_RETURN_IF_ERROR(InstallImageHeadIfNeeded(*study->topics));
  auto report =
      pipeline::AnalyzeStudy(req.drive_dirs, *study, options, model ? &*model : nullptr);
  if (!report) return report.status();
  for (auto& [name, content] :
       pipeline::AnalysisFiles(*report, req.drive_dirs, input_options, options, req.model_path)) {
    HEED_RETURN_IF_ERROR(out.Add(name, content));
  }
  HEED_RETURN_IF_ERROR(out.Commit());
  pipeline::TimingStage("outputs written");
  for (const auto& w : report->warnings) log("warning: " + w);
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
  CLI::App* sub =
      app.add_subcommand("analyze",
                         "Analyse drives (folders, or recordings with --topics) with the paper's "
                         "method (docs/method.md "
                         "M3-M8): writes OUT_DIR/cases.csv,\n"
                         "OUT_DIR/drivers.csv (the paper's Table II) and OUT_DIR/model.json.");
  sub->add_option("drives", req->drive_dirs,
                  "Drive folders (head.csv, objects.csv, ego.csv, optional drive.yaml) or "
                  "recordings (.bag, .mcap, rosbag2 folders; with --topics)")
      ->required()
      ->check(CLI::ExistingPath);
  sub->add_option("--topics", req->topics_path,
                  "Topic map YAML for the recordings among the drives (docs/method.md M10)");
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
         "paper (default): docs/method.md exactly; heed: what the head rests on (fixations "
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
  AddRecordingLimitFlags(sub, &req->limits);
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
