#include "heed/headpose/eval.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "heed/core/csv.h"

namespace heed::headpose {

Result<std::vector<PoseLabel>> LoadPoseLabels(const std::string& path) {
  auto reader = CsvReader::Open(path);
  if (!reader.ok()) return reader.status();
  CsvReader& r = **reader;
  int cols[4];
  const char* names[4] = {"image", "pitch_deg", "yaw_deg", "roll_deg"};
  for (int i = 0; i < 4; ++i) {
    auto c = r.RequireColumn(names[i]);
    if (!c.ok()) return c.status();
    cols[i] = *c;
  }
  std::vector<PoseLabel> out;
  while (r.Next()) {
    PoseLabel l;
    l.image = std::string(r.Field(cols[0]));
    if (l.image.empty()) return r.RowError(cols[0], "empty image name");
    double v[3];
    for (int i = 0; i < 3; ++i) {
      auto d = r.Double(cols[i + 1]);
      if (!d.ok()) return d.status();
      if (!std::isfinite(*d) || std::abs(*d) > 180) {
        return r.RowError(cols[i + 1], "angle must be finite and within +-180 deg");
      }
      v[i] = *d;
    }
    l.angles = {v[1], v[0], v[2]};
    out.push_back(std::move(l));
  }
  if (!r.status().ok()) return r.status();
  if (out.empty()) return InvalidInput(path + ": no labelled images");
  return out;
}

std::string ResolveImage(const std::string& dir, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path base = fs::path(dir) / name;
  if (fs::is_regular_file(base)) return base.string();
  for (const char* ext : {".jpg", ".png", ".jpeg", ".bmp"}) {
    fs::path p = base;
    p += ext;
    if (fs::is_regular_file(p)) return p.string();
  }
  return base.string();
}

std::string HeadPoseEvalOptions::Validate() const {
  if (std::string e = headpose.Validate(); !e.empty()) return e;
  if (folds < 0 || folds == 1) return "folds must be 0 (no cross-validation) or >= 2";
  if (!(bin_deg > 0 && bin_deg <= 90)) return "bin_deg must be in (0, 90]";
  if (threads < 1) return "threads must be >= 1";
  return fit.Validate();
}

namespace {

// Runs `work(i, worker)` for i in [0, n) on `threads` workers, each with its own state.
template <typename State, typename Make, typename Work>
Status ParallelFor(size_t n, int threads, Make make, Work work, const EvalProgress& progress) {
  std::atomic<size_t> next{0}, done{0};
  std::mutex mu;
  Status first_error;
  auto run = [&] {
    auto state = make();
    if (!state.ok()) {
      std::lock_guard<std::mutex> lock(mu);
      if (first_error.ok()) first_error = state.status();
      return;
    }
    for (size_t i; (i = next.fetch_add(1)) < n;) {
      work(i, **state);
      const size_t d = done.fetch_add(1) + 1;
      if (progress) {
        std::lock_guard<std::mutex> lock(mu);
        progress(d, n);
      }
    }
  };
  std::vector<std::thread> pool;
  const int k = std::max(1, std::min<int>(threads, static_cast<int>(n)));
  for (int t = 1; t < k; ++t) pool.emplace_back(run);
  run();
  for (auto& t : pool) t.join();
  return first_error;
}

void Accumulate(ErrorGroup* g, const EvalImage& im) {
  ++g->samples;
  if (!im.detected) return;
  ++g->detected;
  g->yaw_mae_deg += std::abs(im.estimate.yaw_deg - im.label.yaw_deg);
  g->pitch_mae_deg += std::abs(im.estimate.pitch_deg - im.label.pitch_deg);
  g->roll_mae_deg += std::abs(im.estimate.roll_deg - im.label.roll_deg);
}

void Finish(ErrorGroup* g) {
  g->detection_rate = g->samples > 0 ? static_cast<double>(g->detected) / g->samples : 0.0;
  if (g->detected > 0) {
    g->yaw_mae_deg /= g->detected;
    g->pitch_mae_deg /= g->detected;
    g->roll_mae_deg /= g->detected;
  }
}

nlohmann::json GroupJson(const ErrorGroup& g) {
  nlohmann::json j = {
      {"samples", g.samples}, {"detected", g.detected}, {"detection_rate", g.detection_rate}};
  if (g.detected > 0) {
    j["yaw_mae_deg"] = g.yaw_mae_deg;
    j["pitch_mae_deg"] = g.pitch_mae_deg;
    j["roll_mae_deg"] = g.roll_mae_deg;
  } else {
    j["yaw_mae_deg"] = nullptr;
    j["pitch_mae_deg"] = nullptr;
    j["roll_mae_deg"] = nullptr;
  }
  return j;
}

}  // namespace

std::vector<LandmarkSample> ComputeLandmarks(const std::vector<PoseLabel>& labels,
                                             const std::string& images_dir,
                                             const HeadPoseOptions& options,
                                             std::shared_ptr<const LandmarkModel> landmarks,
                                             const FaceModel& model, int threads,
                                             const EvalProgress& progress) {
  std::vector<LandmarkSample> out(labels.size());
  const double focal =
      options.mode == HeadMode::kCrop ? options.crop_focal_factor : options.detect_focal_factor;
  const Status st = ParallelFor<std::unique_ptr<HeadPoseEstimator>>(
      labels.size(), threads, [&] { return HeadPoseEstimator::Create(options, landmarks, model); },
      [&](size_t i, HeadPoseEstimator& est) {
        LandmarkSample& s = out[i];
        s.sample.label = labels[i].angles;
        const std::string file = ResolveImage(images_dir, labels[i].image);
        cv::Mat img;
        try {
          img = cv::imread(file, cv::IMREAD_COLOR);
        } catch (const cv::Exception&) {
          img.release();
        }
        if (img.empty()) {
          s.failure = file + ": unreadable image";
          return;
        }
        est.Reset();                            // independent photos: no box reuse
        const FrameResult r = est.Locate(img);  // the pose is solved by the caller's model
        s.sample.image_width = img.cols;
        s.sample.image_height = img.rows;
        s.sample.focal_factor = focal;
        if (!r.has_landmarks) {
          s.failure = r.failure;
          return;
        }
        s.ok = true;
        s.sample.landmarks = r.landmarks;
        s.score = r.detector_score;
        s.landmark_fits = r.landmark_fits;
      },
      progress);
  if (!st.ok()) {
    for (LandmarkSample& s : out) {
      s.ok = false;
      s.failure = st.message();
    }
  }
  return out;
}

Result<HeadPoseEvalSummary> EvaluateHeadPose(const std::vector<PoseLabel>& labels,
                                             const std::string& images_dir,
                                             const HeadPoseEvalOptions& options,
                                             std::shared_ptr<const LandmarkModel> landmarks,
                                             const FaceModel& model, const EvalProgress& progress) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("headpose eval: " + e);
  if (!std::filesystem::is_directory(images_dir)) {
    return IoError(images_dir + ": no such folder");
  }
  if (labels.empty()) return InvalidInput("headpose eval: no labels");
  const auto t0 = std::chrono::steady_clock::now();
  // Fail early on a missing detector model rather than per image.
  {
    auto probe = HeadPoseEstimator::Create(options.headpose, landmarks, model);
    if (!probe.ok()) return probe.status();
  }
  std::vector<LandmarkSample> lm = ComputeLandmarks(labels, images_dir, options.headpose, landmarks,
                                                    model, options.threads, progress);
  HeadPoseEvalSummary sum;
  {
    size_t fits = 0, with = 0;
    for (const LandmarkSample& s : lm) {
      if (!s.ok) continue;
      fits += s.landmark_fits;
      ++with;
    }
    sum.mean_landmark_fits = with > 0 ? static_cast<double>(fits) / with : 0.0;
  }
  sum.folds = options.folds;
  sum.mode = options.headpose.mode == HeadMode::kCrop ? "crop" : "detect";
  sum.solver = PoseSolverName(options.headpose.solver);
  sum.detector = options.headpose.mode == HeadMode::kCrop
                     ? "none"
                     : (options.headpose.detector == DetectorKind::kHog ? "hog" : "blazeface");
  sum.model_source = options.folds >= 2 ? fmt::format("{}-fold cross-validated fits", options.folds)
                                        : model.source;
  // Folds: labels sorted by yaw and dealt round-robin, so every fold spans all poses.
  std::vector<int> fold(labels.size(), 0);
  if (options.folds >= 2) {
    std::vector<size_t> order(labels.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return labels[a].angles.yaw_deg < labels[b].angles.yaw_deg;
    });
    for (size_t k = 0; k < order.size(); ++k) fold[order[k]] = static_cast<int>(k % options.folds);
  }
  std::vector<FaceModel> models(std::max(1, options.folds), model);
  if (options.folds >= 2) {
    for (int f = 0; f < options.folds; ++f) {
      std::vector<LabelledLandmarks> train;
      for (size_t i = 0; i < lm.size(); ++i) {
        if (lm[i].ok && fold[i] != f) train.push_back(lm[i].sample);
      }
      auto fit = FitFaceModel(train, options.fit, model);
      if (!fit.ok()) return fit.status().WithContext(fmt::format("fold {}", f + 1));
      models[f] = fit->model;
    }
  }
  sum.images.resize(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    EvalImage& im = sum.images[i];
    im.image = labels[i].image;
    im.label = labels[i].angles;
    if (!lm[i].ok) {
      im.failure = lm[i].failure;
      continue;
    }
    const LabelledLandmarks& s = lm[i].sample;
    const CameraIntrinsics k =
        CameraIntrinsics::Default(s.image_width, s.image_height, s.focal_factor);
    auto pose = SolvePose(s.landmarks, k, models[options.folds >= 2 ? fold[i] : 0],
                          options.headpose.solver);
    if (!pose.ok()) {
      im.failure = pose.status().message();
      continue;
    }
    im.detected = true;
    im.estimate = pose->angles;
    im.confidence = lm[i].score;
  }
  const int nbins = static_cast<int>(std::ceil(180.0 / options.bin_deg - 1e-9));
  for (int b = 0; b < nbins; ++b) {
    EvalBin bin;
    bin.lo_deg = -90.0 + b * options.bin_deg;
    bin.hi_deg = std::min(90.0, bin.lo_deg + options.bin_deg);
    sum.bins.push_back(bin);
  }
  for (const EvalImage& im : sum.images) {
    Accumulate(&sum.all, im);
    if (std::abs(im.label.yaw_deg) <= 45.0) Accumulate(&sum.abs_yaw_le_45, im);
    int b = static_cast<int>(std::floor((im.label.yaw_deg + 90.0) / options.bin_deg));
    b = std::clamp(b, 0, nbins - 1);
    Accumulate(&sum.bins[b].errors, im);
  }
  Finish(&sum.all);
  Finish(&sum.abs_yaw_le_45);
  for (EvalBin& b : sum.bins) Finish(&b.errors);
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

nlohmann::json EvalToJson(const HeadPoseEvalSummary& s) {
  nlohmann::json j;
  j["mode"] = s.mode;
  j["solver"] = s.solver;
  j["detector"] = s.detector;
  j["folds"] = s.folds;
  j["model"] = s.model_source;
  j["seconds"] = s.seconds;
  j["mean_landmark_fits"] = s.mean_landmark_fits;
  j["abs_yaw_le_45"] = GroupJson(s.abs_yaw_le_45);
  j["all"] = GroupJson(s.all);
  j["bins"] = nlohmann::json::array();
  for (const EvalBin& b : s.bins) {
    nlohmann::json g = GroupJson(b.errors);
    g["lo_deg"] = b.lo_deg;
    g["hi_deg"] = b.hi_deg;
    j["bins"].push_back(g);
  }
  j["images"] = nlohmann::json::array();
  for (const EvalImage& im : s.images) {
    nlohmann::json e = {
        {"image", im.image}, {"label_yaw_deg", im.label.yaw_deg}, {"detected", im.detected}};
    if (im.detected) {
      e["yaw_deg"] = im.estimate.yaw_deg;
      e["pitch_deg"] = im.estimate.pitch_deg;
      e["roll_deg"] = im.estimate.roll_deg;
    } else {
      e["failure"] = im.failure;
    }
    j["images"].push_back(e);
  }
  return j;
}

std::string FormatEvalTable(const HeadPoseEvalSummary& s) {
  std::string out = fmt::format("mode {}, detector {}, solver {}, model: {}\n", s.mode, s.detector,
                                s.solver, s.model_source);
  out += fmt::format("{:>15} {:>8} {:>9} {:>9} {:>10} {:>10}\n", "yaw bin (deg)", "samples",
                     "detected", "yaw MAE", "pitch MAE", "roll MAE");
  auto row = [&](const std::string& name, const ErrorGroup& g) {
    if (g.detected > 0) {
      out += fmt::format("{:>15} {:>8} {:>8.1f}% {:>9.2f} {:>10.2f} {:>10.2f}\n", name, g.samples,
                         100.0 * g.detection_rate, g.yaw_mae_deg, g.pitch_mae_deg, g.roll_mae_deg);
    } else {
      out += fmt::format("{:>15} {:>8} {:>8.1f}% {:>9} {:>10} {:>10}\n", name, g.samples,
                         100.0 * g.detection_rate, "-", "-", "-");
    }
  };
  for (const EvalBin& b : s.bins) {
    if (b.errors.samples == 0) continue;
    row(fmt::format("[{:.0f}, {:.0f})", b.lo_deg, b.hi_deg), b.errors);
  }
  row("|yaw| <= 45", s.abs_yaw_le_45);
  row("all", s.all);
  out += fmt::format("landmark fits per face: {:.2f}\n", s.mean_landmark_fits);
  return out;
}

Result<FitOnLabelsSummary> FitFaceModelOnLabels(const std::vector<PoseLabel>& labels,
                                                const std::string& images_dir,
                                                const std::string& crops_dir,
                                                std::shared_ptr<const LandmarkModel> landmarks,
                                                const FaceFitOptions& options, int threads,
                                                const EvalProgress& progress) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("face fit: " + e);
  for (const std::string& d : {images_dir, crops_dir}) {
    if (!std::filesystem::is_directory(d)) return IoError(d + ": no such folder");
  }
  FitOnLabelsSummary out;
  out.model = DefaultFaceModel();
  // 1. Box mappings from dlib HOG boxes (no labels used).
  struct Boxes {
    bool blaze_pair = false, crop_pair = false;
    FaceBox blaze, hog, crop_whole, crop_hog;
    cv::Mat crop_gray;
  };
  std::vector<Boxes> boxes(labels.size());
  struct Detectors {
    std::unique_ptr<BlazeFaceDetector> blaze;
    std::unique_ptr<HogFaceDetector> hog;
  };
  const Status st = ParallelFor<std::unique_ptr<Detectors>>(
      labels.size(), threads,
      []() -> Result<std::unique_ptr<Detectors>> {
        auto d = std::make_unique<Detectors>();
        auto bf = BlazeFaceDetector::Create({});
        if (!bf.ok()) return bf.status();
        d->blaze = std::move(*bf);
        d->hog = std::make_unique<HogFaceDetector>(0);
        return d;
      },
      [&](size_t i, Detectors& d) {
        Boxes& b = boxes[i];
        cv::Mat img = cv::imread(ResolveImage(images_dir, labels[i].image), cv::IMREAD_COLOR);
        if (!img.empty()) {
          cv::Mat gray;
          cv::cvtColor(img, gray, cv::COLOR_BGR2GRAY);
          auto bf = d.blaze->Detect(img);
          auto hg = d.hog->Detect(gray);
          const int kb = PickMainFace(bf, img.cols, img.rows);
          const int kh = PickMainFace(hg, img.cols, img.rows);
          if (kb >= 0 && kh >= 0 &&
              std::hypot(bf[kb].cx - hg[kh].cx, bf[kb].cy - hg[kh].cy) < 0.3 * bf[kb].w) {
            b.blaze_pair = true;
            b.blaze = bf[kb];
            b.hog = hg[kh];
          }
        }
        cv::Mat crop = cv::imread(ResolveImage(crops_dir, labels[i].image), cv::IMREAD_GRAYSCALE);
        if (!crop.empty()) {
          const int pad = crop.cols / 2;
          cv::Mat padded;
          cv::copyMakeBorder(crop, padded, pad, pad, pad, pad, cv::BORDER_REPLICATE);
          auto hg = d.hog->Detect(padded);
          const int kh = PickMainFace(hg, padded.cols, padded.rows);
          if (kh >= 0) {
            b.crop_pair = true;
            b.crop_whole.cx = crop.cols / 2.0;
            b.crop_whole.cy = crop.rows / 2.0;
            b.crop_whole.w = crop.cols;
            b.crop_whole.h = crop.rows;
            b.crop_hog = hg[kh];
            b.crop_hog.cx -= pad;
            b.crop_hog.cy -= pad;
            b.crop_gray = crop;
          }
        }
      },
      progress);
  if (!st.ok()) return st;
  std::vector<FaceBox> src, dst, csrc, cdst;
  for (const Boxes& b : boxes) {
    if (b.blaze_pair) {
      src.push_back(b.blaze);
      dst.push_back(b.hog);
    }
    if (b.crop_pair) {
      csrc.push_back(b.crop_whole);
      cdst.push_back(b.crop_hog);
    }
  }
  if (src.size() < 10 || csrc.size() < 10) {
    return CannotFit(
        fmt::format("face fit: too few faces found by dlib's HOG detector to fit the "
                    "box mappings ({} images, {} crops; need 10 each)",
                    src.size(), csrc.size()));
  }
  out.blazeface_pairs = static_cast<int>(src.size());
  out.crop_pairs = static_cast<int>(csrc.size());
  out.model.blazeface_mapping = FitBoxMapping(src, dst);
  out.model.blazeface_keypoint_mapping = FitKeypointBoxMapping(src, dst);
  out.model.crop_mapping = FitBoxMapping(csrc, cdst);
  {
    // The crop mode's second pass: from the landmarks in the fixed crop box to the HOG box.
    std::vector<FaceBox> rsrc, rdst;
    for (Boxes& b : boxes) {
      if (!b.crop_pair) continue;
      const FaceBox first = out.model.crop_mapping.Apply(b.crop_whole);
      rsrc.push_back(WithLandmarkKeypoints(first, landmarks->Fit(b.crop_gray, first)));
      rdst.push_back(b.crop_hog);
      b.crop_gray.release();
    }
    out.model.crop_refine_mapping = FitKeypointBoxMapping(rsrc, rdst);
  }
  // 2. Landmarks in both modes with those mappings, then the face.
  std::vector<LabelledLandmarks> train;
  for (HeadMode mode : {HeadMode::kDetect, HeadMode::kCrop}) {
    HeadPoseOptions o;
    o.mode = mode;
    const auto lm = ComputeLandmarks(labels, mode == HeadMode::kCrop ? crops_dir : images_dir, o,
                                     landmarks, out.model, threads, nullptr);
    for (const LandmarkSample& s : lm) {
      if (s.ok) train.push_back(s.sample);
    }
  }
  auto fit = FitFaceModel(train, options, out.model);
  if (!fit.ok()) return fit.status();
  out.fit = *fit;
  out.model = fit->model;
  out.model.source = fmt::format(
      "heed headpose fit on {} labelled faces ({} landmark sets within +-{:.0f} deg yaw, images "
      "and crops); box mappings from {} BlazeFace/HOG pairs and {} crops",
      labels.size(), fit->samples_used, options.max_abs_yaw_deg, src.size(), csrc.size());
  return out;
}

}  // namespace heed::headpose
