// heed headpose: head pose from driver-camera images or video into head.csv; `eval` on
// labelled faces; `fit` of the face model.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "heed/cli/commands.h"
#include "heed/core/drive.h"
#include "heed/headpose/eval.h"
#include "heed/headpose/sequence.h"
#include "heed/io/output_dir.h"

namespace heed::cli {
namespace {

using namespace heed::headpose;  // NOLINT(google-build-using-namespace)

struct CommonArgs {
  std::string mode = "detect", solver = "full", detector = "blazeface", face_model, blazeface;
  bool clahe = false, quiet = false;
  int threads = 0;
  double focal_factor = 0.0;
  std::string refine = "3";
  double refine_min_shift = HeadPoseOptions{}.crop_refine_min_shift;
  int coarse_levels = HeadPoseOptions{}.crop_coarse_levels;
};

void AddCommon(CLI::App* sub, CommonArgs* a) {
  sub->add_option(
         "--mode", a->mode,
         "detect: find the face (BlazeFace or HOG); crop: the image is already a head crop")
      ->capture_default_str();
  sub->add_option(
         "--solver", a->solver,
         "ippe4: the paper's 4-point IPPE; full: EPnP + LM on the 68 landmarks of a 3D face")
      ->capture_default_str();
  sub->add_option("--detector", a->detector, "blazeface or hog (dlib)")->capture_default_str();
  sub->add_option("--face-model", a->face_model, "face model JSON (default: the built-in one)");
  sub->add_option("--blazeface-model", a->blazeface, "BlazeFace ONNX file (default: installed)");
  sub->add_option("--focal-factor", a->focal_factor,
                  "Without --calib: focal length = factor x the image's larger side (default 1 in "
                  "detect mode, 4 in crop mode)");
  sub->add_option(
         "--refine", a->refine,
         "Crop mode: landmark passes after the first, each in a box re-placed from the "
         "previous landmarks: auto (up to 3, only while the box moves by --refine-min-shift) "
         "or 0..9 (3: the most accurate on AFLW2000 crops)")
      ->capture_default_str();
  sub->add_option("--refine-min-shift", a->refine_min_shift,
                  "Crop mode, --refine auto: refine again when the box would move by at least "
                  "this fraction of its width")
      ->capture_default_str();
  sub->add_option("--coarse-levels", a->coarse_levels,
                  "Crop mode: cascade levels of the passes that only place the next box (0: all "
                  "of them)")
      ->capture_default_str();
  sub->add_flag("--clahe", a->clahe, "Contrast-limited histogram equalisation (IR images)");
  sub->add_option("--threads", a->threads, "Worker threads (default: all cores)");
  sub->add_flag("-q,--quiet", a->quiet, "No progress or summary");
}

Result<HeadPoseOptions> ParseCommon(const CommonArgs& a) {
  HeadPoseOptions o;
  auto mode = ParseHeadMode(a.mode);
  if (!mode.ok()) return mode.status();
  auto solver = ParsePoseSolver(a.solver);
  if (!solver.ok()) return solver.status();
  auto det = ParseDetectorKind(a.detector);
  if (!det.ok()) return det.status();
  o.mode = *mode;
  o.solver = *solver;
  o.detector = *det;
  o.blazeface.model_path = a.blazeface;
  o.clahe = a.clahe;
  if (Status st = ParseRefine(a.refine, &o); !st.ok()) return st;
  o.crop_refine_min_shift = a.refine_min_shift;
  o.crop_coarse_levels = a.coarse_levels;
  if (a.focal_factor > 0) o.detect_focal_factor = o.crop_focal_factor = a.focal_factor;
  if (std::string e = o.Validate(); !e.empty()) return InvalidInput(e);
  return o;
}

int Threads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

Result<FaceModel> LoadModel(const std::string& path) {
  if (path.empty()) return DefaultFaceModel();
  return LoadFaceModel(path);
}

}  // namespace

void RegisterHeadpose(CLI::App& app, CommandContext& ctx) {
  struct Args {
    CommonArgs common;
    std::string input, out, calib, times, ego;
    double fps = 0.0, camera_yaw = 0.0, camera_pitch = 0.0;
    std::string neutral = "0";
    // eval / fit
    std::string images, labels, json, crops;
    int folds = 2;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "headpose",
      "Head pose from driver-camera images or video (BlazeFace + dlib landmarks + PnP) into\n"
      "head.csv (docs/method.md M2) in the vehicle frame. `heed headpose eval` measures it on "
      "labelled "
      "faces.");
  sub->require_subcommand(0, 1);
  sub->add_option("input", args->input, "Image folder (sorted by name), video file or one image");
  sub->add_option("--out", args->out, "head.csv to write (- : stdout)");
  AddCommon(sub, &args->common);
  sub->add_option("--calib", args->calib, "OpenCV camera calibration YAML (camera_matrix, ...)");
  sub->add_option("--fps", args->fps,
                  "Frame rate of an image folder (t = index / fps; default 30)");
  sub->add_option("--times", args->times, "CSV with a column t, one row per frame");
  sub->add_option("--camera-yaw", args->camera_yaw,
                  "Bearing of the camera seen from the driver's head, deg, left positive")
      ->capture_default_str();
  sub->add_option("--camera-pitch", args->camera_pitch,
                  "Elevation of the camera above the driver's eyes, deg")
      ->capture_default_str();
  sub->add_option("--neutral-yaw", args->neutral,
                  "Driver's neutral yaw offset in deg, or 'auto': the median yaw while driving "
                  "straight (needs --ego)")
      ->capture_default_str();
  sub->add_option("--ego", args->ego, "ego.csv of the drive (for --neutral-yaw auto)");

  CLI::App* eval = sub->add_subcommand("eval", "Measure the stage on faces with head-pose labels");
  eval->add_option("--images", args->images, "Folder of the labelled images")->required();
  eval->add_option("--labels", args->labels, "CSV image,pitch_deg,yaw_deg,roll_deg")->required();
  eval->add_option("--json", args->json, "Write the results as JSON");
  eval->add_option("--folds", args->folds,
                   "Cross-validate the face model with this many folds (0: use the model as is)")
      ->capture_default_str();
  AddCommon(eval, &args->common);

  CLI::App* fit = sub->add_subcommand(
      "fit", "Fit the face model (3D face, IPPE template, box mappings) on labelled faces");
  fit->add_option("--images", args->images, "Folder of the labelled photos")->required();
  fit->add_option("--crops", args->crops, "Folder of the same faces as head crops")->required();
  fit->add_option("--labels", args->labels, "CSV image,pitch_deg,yaw_deg,roll_deg")->required();
  fit->add_option("--out", args->out, "Face model JSON to write")->required();
  fit->add_option("--threads", args->common.threads, "Worker threads (default: all cores)");
  fit->add_flag("-q,--quiet", args->common.quiet, "No progress");

  auto run = [args, eval, fit]() {
    const CommonArgs& c = args->common;
    const bool is_eval = eval->parsed(), is_fit = fit->parsed();
    {
      io::InputFiles inputs;
      for (const std::string& in : {args->input, args->calib, args->times, args->ego,
                                    args->labels, c.face_model}) {
        inputs.Add(in);
      }
      const std::string& out = is_eval ? args->json : args->out;
      if (const Status st = inputs.CheckOutput(out, is_eval ? "--json" : "--out"); !st.ok()) {
        return ReportError(st);
      }
    }
    if (is_fit) {
      auto labels = LoadPoseLabels(args->labels);
      if (!labels.ok()) return ReportError(labels.status());
      auto lm = LandmarkModel::Load(DefaultShapePredictorPath());
      if (!lm.ok()) return ReportError(lm.status());
      auto r =
          FitFaceModelOnLabels(*labels, args->images, args->crops, *lm, FaceFitOptions{},
                               Threads(c.threads), ProgressPrinter(c.quiet, "headpose", "boxes"));
      if (!r.ok()) return ReportError(r.status());
      const Status st = SaveFaceModel(r->model, args->out);
      if (!st.ok()) return ReportError(st);
      if (!c.quiet) {
        fmt::print(
            "{}\nmean landmark residual {:.3f} eye-corner distances; depth scale {:.1f}; IPPE "
            "template jaw "
            "half-width {:.4f} m, {:.4f} m below the eyes; written to {}\n",
            r->model.source, r->fit.mean_residual, r->fit.depth_scale,
            r->model.ippe_template[3].x(), r->model.ippe_template[3].y(), args->out);
      }
      return 0;
    }
    auto options = ParseCommon(c);
    if (!options.ok()) return ReportError(options.status());
    auto model = LoadModel(c.face_model);
    if (!model.ok()) return ReportError(model.status());
    auto lm = LandmarkModel::Load(DefaultShapePredictorPath());
    if (!lm.ok()) return ReportError(lm.status());
    if (is_eval) {
      auto labels = LoadPoseLabels(args->labels);
      if (!labels.ok()) return ReportError(labels.status());
      HeadPoseEvalOptions eo;
      eo.headpose = *options;
      eo.folds = args->folds;
      eo.threads = Threads(c.threads);
      auto sum = EvaluateHeadPose(*labels, args->images, eo, *lm, *model,
                                  ProgressPrinter(c.quiet, "headpose", "images"));
      if (!sum.ok()) return ReportError(sum.status());
      if (!args->json.empty()) {
        const Status st = io::WriteFileAtomically(args->json, EvalToJson(*sum).dump(1) + "\n");
        if (!st.ok()) return ReportError(st);
      }
      fmt::print("{}", FormatEvalTable(*sum));
      if (!c.quiet) fmt::print(stderr, "heed headpose eval: {:.1f} s\n", sum->seconds);
      return 0;
    }
    if (args->input.empty() || args->out.empty()) {
      return ReportError(InvalidInput("headpose: give INPUT and --out (see heed headpose --help)"));
    }
    SequenceOptions so;
    so.headpose = *options;
    so.fps = args->fps;
    so.times_path = args->times;
    so.calib_path = args->calib;
    so.ego_path = args->ego;
    so.threads = Threads(c.threads);
    so.vehicle.camera_yaw_deg = args->camera_yaw;
    so.vehicle.camera_pitch_deg = args->camera_pitch;
    if (args->neutral == "auto") {
      if (args->ego.empty()) {
        return ReportError(InvalidInput("headpose: --neutral-yaw auto needs --ego ego.csv"));
      }
      so.vehicle.neutral_yaw_deg = kNaN;
    } else {
      double v = 0;
      try {
        size_t pos = 0;
        v = std::stod(args->neutral, &pos);
        if (pos != args->neutral.size() || !std::isfinite(v)) throw std::invalid_argument("");
      } catch (const std::exception&) {
        return ReportError(InvalidInput(
            "headpose: --neutral-yaw must be a number or 'auto', got '" + args->neutral + "'"));
      }
      so.vehicle.neutral_yaw_deg = v;
    }
    auto sum = ProcessSequence(args->input, so, *lm, *model,
                               ProgressPrinter(c.quiet, "headpose", "frames"));
    if (!sum.ok()) return ReportError(sum.status());
    const Status st = io::WriteOutput(args->out, FormatHeadCsv(*sum));
    if (!st.ok()) return ReportError(st);
    if (!c.quiet) {
      fmt::print(
          SummaryStream({args->out}), "{} frames, face in {} ({} unreadable); neutral yaw {:.2f} deg{}; {:.1f} frames/s; "
          "wrote {}\n",
          sum->frames, sum->with_face, sum->unreadable, sum->neutral_yaw_deg,
          sum->neutral_calibrated ? " (calibrated while driving straight)" : "",
          sum->frames / std::max(1e-9, sum->seconds), args->out);
    }
    return 0;
  };
  ctx.runs.emplace_back(eval, run);
  ctx.runs.emplace_back(fit, run);
  ctx.runs.emplace_back(sub, run);
}

}  // namespace heed::cli
