// heed localise: 2D boxes and lidar scans to detections (t,class,x_m,y_m) for `heed track`.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/io/boxes.h"
#include "heed/io/kitti.h"
#include "heed/io/output_dir.h"
#include "heed/perception/lidar_camera.h"

namespace heed::cli {

void RegisterLocalise(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string boxes, calib, clouds, out;
    double ground_z_m = -1.65;
    double min_score = 0.0;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "localise",
      "Localise 2D detection boxes in lidar scans (the paper's perception stage): the points in\n"
      "each box, clustered, the cluster that best explains the box, its centre by an L-shape fit.\n"
      "Writes detections (t,class,x_m,y_m in the vehicle frame) for `heed track`.");
  sub->add_option("boxes", args->boxes,
                  "BOXES.csv: t,frame,class,x1,y1,x2,y2[,score], pixels of image 2, sorted by t")
      ->required();
  sub->add_option("--calib", args->calib, "KITTI calibration file (P2, R0_rect, Tr_velo_to_cam)")
      ->required();
  sub->add_option("--clouds", args->clouds,
                  "Folder of KITTI velodyne scans, FRAME as six digits: 000042.bin")
      ->required();
  sub->add_option("--out", args->out, "detections CSV to write (- : stdout)")->required();
  sub->add_option("--ground-z", args->ground_z_m,
                  "Ground height in the vehicle frame, m (KITTI: camera 0 is 1.65 m up)")
      ->capture_default_str();
  sub->add_option("--min-score", args->min_score, "Ignore boxes scoring below this")
      ->capture_default_str();
  sub->add_flag("-q,--quiet", args->quiet, "No progress or summary");
  ctx.runs.emplace_back(sub, [args]() {
    if (!std::isfinite(args->min_score)) {
      return ReportError(InvalidInput("--min-score must be a finite number"));
    }
    io::InputFiles inputs;
    for (const std::string* in : {&args->boxes, &args->calib, &args->clouds}) inputs.Add(*in);
    if (const Status st = inputs.CheckOutput(args->out, "--out"); !st.ok()) return ReportError(st);
    auto boxes = io::ReadBoxesCsv(args->boxes, args->min_score);
    if (!boxes) return ReportError(boxes.status());
    auto calib = io::ReadKittiCalib(args->calib);
    if (!calib) return ReportError(calib.status());
    if (!std::filesystem::is_directory(args->clouds)) {
      return ReportError(IoError(args->clouds + ": no such folder (--clouds)"));
    }
    perception::LocaliserOptions options;
    options.ground_z_m = args->ground_z_m;
    if (std::string e = options.Validate(); !e.empty()) {
      return ReportError(InvalidInput("localise: " + e));
    }
    const std::vector<perception::CameraModel> cameras = {calib->Camera2()};
    const Eigen::Matrix4d vehicle_from_velo = calib->VehicleFromVelo();
    std::string out = "t,class,x_m,y_m,frame,points\n";
    std::map<std::string, size_t> failures;
    size_t n_boxes = 0, n_out = 0;
    auto progress = ProgressPrinter(args->quiet, "localise", "frames");
    const size_t n_frames = boxes->frames.size();
    for (size_t f = 0; f < n_frames; ++f) {
      const io::FrameBoxes& fb = boxes->frames[f];
      if (!fb.boxes.empty()) {
        const std::string path = fmt::format("{}/{:06d}.bin", args->clouds, fb.frame);
        auto cloud = io::ReadKittiVelodyne(path);
        if (!cloud) {
          return ReportError(
              cloud.status().WithContext(fmt::format("frame {} (t = {})", fb.frame, fb.t)));
        }
        auto res = perception::LocaliseBoxes(*cloud, vehicle_from_velo, cameras, fb.boxes, options);
        if (!res) return ReportError(res.status().WithContext(fmt::format("frame {}", fb.frame)));
        for (const perception::LocalisedObject& o : *res) {
          ++n_boxes;
          if (!o.ok) {
            ++failures[o.failure];
            continue;
          }
          out += fmt::format("{:.6f},{},{:.3f},{:.3f},{},{}\n", fb.t, ObjectClassName(o.cls),
                             o.centre_m.x(), o.centre_m.y(), fb.frame, o.points);
          ++n_out;
        }
      }
      if (progress) progress(f + 1, n_frames);
    }
    if (const Status st = io::WriteOutput(args->out, out); !st.ok()) return ReportError(st);
    if (!args->quiet) {
      std::FILE* const summary = SummaryStream({args->out});
      fmt::print(summary, "{} frames, {} boxes -> {} detections in {}", n_frames, n_boxes, n_out,
                 args->out);
      if (boxes->unknown_class + boxes->below_score > 0) {
        fmt::print(summary, " ({} rows of unknown class, {} below --min-score ignored)",
                   boxes->unknown_class, boxes->below_score);
      }
      fmt::print(summary, "\n");
      for (const auto& [why, n] : failures) {
        fmt::print(summary, "  not localised: {} x {}\n", n, why);
      }
    }
    return 0;
  });
}

}  // namespace heed::cli
