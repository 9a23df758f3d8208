#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/io/kitti.h"
#include "heed/io/output_dir.h"
#include "heed/perception/kitti_lidar.h"
#include "heed/tracking/kitti.h"
#include "heed/tracking/vo_ma.h"

namespace heed::cli {
namespace {

// Detections for `eval kitti-tracking --detections localised`: the kept objects' 2D boxes
// localised in a scan ray-cast from all of the frame's labels (perception::LocaliseKittiFrame).
Result<tracking::KittiDetector> LocalisingDetector(const std::string& dir, const std::string& seq,
                                                   uint64_t seed) {
  auto calib = io::ReadKittiCalib(dir + "/calib/" + seq + ".txt");
  if (!calib.ok()) return calib.status();
  return tracking::KittiDetector(
      [calib = *calib, seed](
          int frame, const std::vector<io::KittiObject>& objects,
          const std::vector<bool>& kept) -> Result<std::vector<tracking::KittiDetection>> {
        auto r = perception::LocaliseKittiFrame(objects, calib, {}, {},
                                                perception::FrameSeed(seed, frame));
        if (!r.ok()) return r.status();
        std::vector<tracking::KittiDetection> out;
        for (size_t k = 0; k < objects.size(); ++k) {
          const perception::LocalisedObject& o = r->objects[k];
          if (kept[k] && o.ok)
            out.push_back({static_cast<int>(o.cls), o.centre_m.x(), o.centre_m.y()});
        }
        return out;
      });
}

}  // namespace

void RegisterEval(CLI::App& app, CommandContext& ctx) {
  CLI::App* eval = app.add_subcommand("eval", "Evaluations on reference scenarios and data");
  eval->require_subcommand(1);
  auto args = std::make_shared<tracking::VoMaOptions>();
  auto json_path = std::make_shared<std::string>();
  CLI::App* vo = eval->add_subcommand(
      "vo-ma",
      "The GM-PHD filter on the Vo & Ma (2006) scenario: Monte Carlo runs, mean OSPA (c = 100 m,\n"
      "p = 1), mean absolute cardinality error, filter time per scan.");
  vo->add_option("--runs", args->runs, "Monte Carlo runs")->capture_default_str();
  vo->add_option("--seed", args->seed, "Random seed")->capture_default_str();
  vo->add_option("--json", *json_path, "Write the figures (and per-scan curves) as JSON");
  struct KittiArgs {
    std::string dir;
    std::vector<std::string> seqs;
    std::string json;
    std::string detections = "simulated";
    tracking::KittiOptions options;
  };
  auto ka = std::make_shared<KittiArgs>();
  CLI::App* kt = eval->add_subcommand(
      "kitti-tracking",
      "The GM-PHD tracker on KITTI tracking sequences with simulated detections (0.9 kept, 0.2 m\n"
      "noise, 2 false per frame) in the vehicle-frame region 0 < x <= 40 m, |y| <= 20 m: OSPA\n"
      "(c = 5 m, p = 1), cardinality error and identity switches per class and overall.");
  kt->add_option("--kitti", ka->dir, "KITTI tracking folder (label_02/, poses/)")->required();
  kt->add_option("--seq", ka->seqs, "Sequences (e.g. 0000 0001); default: every label_02 file");
  kt->add_option("--seed", ka->options.seed, "Random seed")->capture_default_str();
  kt->add_option("--json", ka->json, "Write the figures as JSON");
  kt->add_option("--measurement-sd", ka->options.measurement_sd_m,
                 "The filters' measurement noise, m (per axis)")
      ->capture_default_str();
  kt->add_option("--detections", ka->detections,
                 "simulated: the kept truth + 0.2 m noise (the protocol); localised: the kept\n"
                 "objects' 2D boxes localised in a lidar scan ray-cast from the frame's labels\n"
                 "(as eval kitti-localisation; needs calib/), clutter as in the protocol")
      ->check(CLI::IsMember({"simulated", "localised"}))
      ->capture_default_str();
  ctx.runs.emplace_back(kt, [ka]() {
    auto listed = io::KittiSequencesOrAll(ka->dir, ka->seqs);
    if (!listed.ok()) return ReportError(listed.status());
    const std::vector<std::string> seqs = std::move(*listed);
    nlohmann::json j = {{"seed", ka->options.seed},
                        {"detections", ka->detections},
                        {"ospa_c_m", ka->options.ospa_c_m},
                        {"ospa_p", ka->options.ospa_p},
                        {"sequences", nlohmann::json::object()}};
    fmt::print("{:>5} {:>7} {:>9} {:>7} {:>6} {:>9} {:>9} {:>9}\n", "seq", "frames", "OSPA (m)",
               "|card|", "idsw", "vehicle", "pedestr.", "cyclist");
    double sum = 0;
    for (const std::string& seq : seqs) {
      tracking::KittiOptions options = ka->options;
      if (ka->detections == "localised") {
        auto d = LocalisingDetector(ka->dir, seq, options.seed);
        if (!d.ok()) return ReportError(d.status());
        options.detector = std::move(*d);
      }
      auto r = tracking::EvalKittiSequence(ka->dir, seq, options);
      if (!r) return ReportError(r.status());
      auto cls = [&](const char* c) {
        const auto it = r->per_class.find(c);
        return it == r->per_class.end() || it->second.frames == 0
                   ? std::string("-")
                   : fmt::format("{:.2f}", it->second.mean_ospa_m);
      };
      fmt::print("{:>5} {:>7} {:>9.3f} {:>7.3f} {:>6} {:>9} {:>9} {:>9}\n", seq, r->overall.frames,
                 r->overall.mean_ospa_m, r->overall.mean_abs_cardinality_error,
                 r->overall.id_switches, cls("vehicle"), cls("pedestrian"), cls("cyclist"));
      sum += r->overall.mean_ospa_m;
      auto score = [](const tracking::TrackingScore& s) {
        return nlohmann::json{{"mean_ospa_m", s.mean_ospa_m},
                              {"mean_abs_cardinality_error", s.mean_abs_cardinality_error},
                              {"id_switches", s.id_switches},
                              {"frames", s.frames},
                              {"truth_objects", s.truth_objects}};
      };
      nlohmann::json js = {{"overall", score(r->overall)},
                           {"seconds_per_frame", r->seconds_per_frame}};
      for (const auto& [c, sc] : r->per_class) js["per_class"][c] = score(sc);
      j["sequences"][seq] = js;
    }
    const double mean = sum / static_cast<double>(seqs.size());
    j["mean_ospa_m"] = mean;
    fmt::print("mean OSPA over {} sequence(s): {:.3f} m\n", seqs.size(), mean);
    if (!ka->json.empty()) {
      if (const Status st = io::WriteFileAtomically(ka->json, j.dump(2) + "\n"); !st.ok()) {
        return ReportError(st);
      }
    }
    return 0;
  });
  struct LocArgs {
    std::string dir, json, errors_csv;
    std::vector<std::string> seqs;
    perception::LocalisationEvalOptions options;
  };
  auto la = std::make_shared<LocArgs>();
  CLI::App* kl = eval->add_subcommand(
      "kitti-localisation",
      "Lidar-camera localisation on KITTI geometry: a 64-beam scan synthesised from each frame's\n"
      "3D boxes and a ground plane in the sequence's real calibration; the real 2D boxes of\n"
      "label_02 are localised in it and compared with the box centres (unoccluded objects).");
  kl->add_option("--kitti", la->dir, "KITTI tracking folder (calib/, label_02/)")->required();
  kl->add_option("--seq", la->seqs, "Sequences; default: every label_02 file");
  kl->add_option("--every", la->options.frame_step, "Every Nth frame")->capture_default_str();
  kl->add_option("--max-range", la->options.max_range_m, "Score objects within this range, m")
      ->capture_default_str();
  kl->add_option("--seed", la->options.seed, "Random seed")->capture_default_str();
  kl->add_option("--json", la->json, "Write the figures as JSON");
  kl->add_option("--errors-csv", la->errors_csv,
                 "Write every scored object (sequence, frame, track, type, size, range, error) "
                 "as CSV");
  ctx.runs.emplace_back(kl, [la]() {
    auto listed = io::KittiSequencesOrAll(la->dir, la->seqs);
    if (!listed.ok()) return ReportError(listed.status());
    const std::vector<std::string> seqs = std::move(*listed);
    auto r = perception::EvalKittiLocalisation(la->dir, seqs, la->options);
    if (!r.ok()) return ReportError(r.status());
    auto score = [&](const perception::LocalisationScore& s) {
      return nlohmann::json{{"objects", s.objects},
                            {"localised", s.localised},
                            {"within_m", la->options.pass_m},
                            {"fraction_within", s.fraction_within},
                            {"median_error_m", s.median_error_m},
                            {"p95_error_m", s.p95_error_m},
                            {"mean_points_error_m", s.mean_points_error_m}};
    };
    fmt::print("{:>10} {:>8} {:>9} {:>10} {:>11} {:>9} {:>14}\n", "", "objects", "localised",
               fmt::format("<= {:.1f} m", la->options.pass_m), "median (m)", "p95 (m)",
               "points mean (m)");
    auto row = [&](const std::string& name, const perception::LocalisationScore& s) {
      fmt::print("{:>10} {:>8} {:>9} {:>9.1f}% {:>11.3f} {:>9.3f} {:>14.3f}\n", name, s.objects,
                 s.localised, 100 * s.fraction_within, s.median_error_m, s.p95_error_m,
                 s.mean_points_error_m);
    };
    nlohmann::json j = {{"frames", r->frames},
                        {"seconds_per_frame", r->seconds_per_frame},
                        {"overall", score(r->overall)}};
    for (const auto& [k, s] : r->per_sequence) {
      row(k, s);
      j["per_sequence"][k] = score(s);
    }
    for (const auto& [k, s] : r->per_class) {
      row(k, s);
      j["per_class"][k] = score(s);
    }
    row("all", r->overall);
    fmt::print("{} frames, {:.2f} ms per frame (localisation)\n", r->frames,
               1e3 * r->seconds_per_frame);
    if (!la->json.empty()) {
      if (const Status st = io::WriteFileAtomically(la->json, j.dump(2) + "\n"); !st.ok()) {
        return ReportError(st);
      }
    }
    if (!la->errors_csv.empty()) {
      std::string csv =
          "sequence,frame,track,type,range_m,length_m,width_m,height_m,ry_rad,localised,"
          "error_m,error_x_m,error_y_m,points\n";
      for (const perception::LocalisedRecord& x : r->records) {
        csv += fmt::format(
            "{},{},{},{},{:.3f},{:.2f},{:.2f},{:.2f},{:.3f},{},{:.3f},{:.3f},{:.3f},{}\n",
            x.sequence, x.frame, x.track, x.type, x.range_m, x.length_m, x.width_m, x.height_m,
            x.ry_rad, x.localised ? 1 : 0, x.error_m, x.error_x_m, x.error_y_m, x.points);
      }
      if (const Status st = io::WriteFileAtomically(la->errors_csv, csv); !st.ok()) {
        return ReportError(st);
      }
    }
    return 0;
  });
  ctx.runs.emplace_back(vo, [args, json_path]() {
    if (const std::string e = args->Validate(); !e.empty()) {
      return ReportError(InvalidInput("eval vo-ma: " + e));
    }
    const tracking::VoMaSummary s = tracking::RunVoMa(*args);
    fmt::print(
        "Vo-Ma scenario, {} runs: mean OSPA {:.2f} m (c = {:g}, p = {:g}), mean |cardinality "
        "error| {:.3f}, {:.1f} us per scan\n",
        args->runs, s.mean_ospa_m, args->ospa_c, args->ospa_p, s.mean_abs_cardinality_error,
        1e6 * s.seconds_per_scan);
    if (!json_path->empty()) {
      nlohmann::json j = {{"runs", args->runs},
                          {"seed", args->seed},
                          {"ospa_c_m", args->ospa_c},
                          {"ospa_p", args->ospa_p},
                          {"mean_ospa_m", s.mean_ospa_m},
                          {"mean_abs_cardinality_error", s.mean_abs_cardinality_error},
                          {"seconds_per_scan", s.seconds_per_scan},
                          {"truth_cardinality", s.truth_cardinality},
                          {"mean_cardinality", s.mean_cardinality},
                          {"mean_ospa_per_scan", s.mean_ospa}};
      if (const Status st = io::WriteFileAtomically(*json_path, j.dump(2) + "\n"); !st.ok()) {
        return ReportError(st);
      }
    }
    return 0;
  });
}

}  // namespace heed::cli
