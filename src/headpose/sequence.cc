#include "heed/headpose/sequence.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <thread>

#include "heed/core/angles.h"
#include "heed/core/csv.h"
#include "heed/io/drive_folder.h"
#include "heed/io/drive_folder_writer.h"

namespace heed::headpose {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
namespace fs = std::filesystem;

bool IsImageFile(const fs::path& p) {
  static const std::set<std::string> kExt = {".jpg", ".jpeg", ".png",  ".bmp", ".pgm",
                                             ".ppm", ".tif",  ".tiff", ".webp"};
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return kExt.count(e) > 0;
}
}  // namespace

std::string VehicleFrameOptions::Validate() const {
  if (!std::isfinite(camera_yaw_deg) || !std::isfinite(camera_pitch_deg)) {
    return "camera mounting angles must be finite";
  }
  if (!(straight_min_speed_mps >= 0) || !(straight_max_yaw_rate_dps > 0)) {
    return "straight-driving thresholds must be positive";
  }
  if (min_straight_frames < 1) return "min_straight_frames must be >= 1";
  return {};
}

std::string SequenceOptions::Validate() const {
  if (std::string e = headpose.Validate(); !e.empty()) return e;
  if (std::string e = vehicle.Validate(); !e.empty()) return e;
  if (!(fps >= 0) || !std::isfinite(fps)) return "fps must be positive";
  if (fps > 0 && !times_path.empty()) return "give either --fps or --times, not both";
  if (threads < 1) return "threads must be >= 1";
  return {};
}

VehicleAngles ToVehicleFrame(const Eigen::Matrix3d& camera_from_head,
                             const VehicleFrameOptions& o) {
  // Camera axes in the vehicle frame for a camera that faces the driver from straight ahead:
  // image right = vehicle left (+y), image down = -z, optical axis = -x.
  Eigen::Matrix3d b;
  b << 0, 0, -1, 1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d mount =
      Eigen::AngleAxisd(o.camera_yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).matrix() *
      Eigen::AngleAxisd(-o.camera_pitch_deg * kDeg, Eigen::Vector3d::UnitY()).matrix();
  // Head axes (forward, left, up) in head coordinates (x image-right, y down, z into the head).
  Eigen::Matrix3d m;
  m << 0, 1, 0, 0, 0, -1, -1, 0, 0;
  const Eigen::Matrix3d r = mount * b * camera_from_head * m;  // vehicle_from_head
  VehicleAngles a;
  a.yaw_deg = std::atan2(r(1, 0), r(0, 0)) / kDeg;
  a.pitch_deg = std::asin(std::clamp(r(2, 0), -1.0, 1.0)) / kDeg;
  a.roll_deg = std::atan2(r(2, 1), r(2, 2)) / kDeg;
  return a;
}

Result<double> CalibrateNeutralYaw(const std::vector<double>& t, const std::vector<double>& yaw,
                                   const std::vector<EgoPose>& ego, const VehicleFrameOptions& o) {
  if (ego.size() < 2) return InvalidInput("neutral calibration needs at least 2 ego poses");
  std::vector<double> picked;
  size_t j = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(yaw[i])) continue;
    while (j + 1 < ego.size() && ego[j + 1].t <= t[i]) ++j;
    if (j + 1 >= ego.size() || t[i] < ego[j].t) continue;
    const EgoPose& a = ego[j];
    const EgoPose& b = ego[j + 1];
    const double dt = b.t - a.t;
    if (!(dt > 0)) continue;
    double speed = a.speed_mps;
    if (!std::isfinite(speed)) speed = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m) / dt;
    const double rate = std::abs(AngleDiffRad(b.heading_rad, a.heading_rad)) / dt / kDeg;
    if (speed >= o.straight_min_speed_mps && rate <= o.straight_max_yaw_rate_dps) {
      picked.push_back(yaw[i]);
    }
  }
  if (static_cast<int>(picked.size()) < o.min_straight_frames) {
    return InvalidInput(fmt::format(
        "neutral calibration: only {} frames with a face while driving straight above {} m/s "
        "(need {}); give --neutral-yaw instead",
        picked.size(), o.straight_min_speed_mps, o.min_straight_frames));
  }
  std::nth_element(picked.begin(), picked.begin() + picked.size() / 2, picked.end());
  return picked[picked.size() / 2];
}

namespace {

struct Frame {
  double t = 0.0;
  std::string source;
  std::string file;  // image file, or empty for decoded video frames
  cv::Mat image;
};

Result<std::vector<double>> ReadTimes(const std::string& path, size_t expected) {
  auto r = CsvReader::Open(path);
  if (!r.ok()) return r.status();
  auto col = (*r)->RequireColumn("t");
  if (!col.ok()) return col.status();
  std::vector<double> t;
  while ((*r)->Next()) {
    auto v = (*r)->Double(*col);
    if (!v.ok()) return v.status();
    if (!std::isfinite(*v)) return (*r)->RowError(*col, "time is not finite");
    if (!t.empty() && *v <= t.back()) {
      return (*r)->RowError(*col, "times must increase strictly (unsorted or duplicate time)");
    }
    t.push_back(*v);
  }
  if (!(*r)->status().ok()) return (*r)->status();
  if (t.size() != expected) {
    return InvalidInput(fmt::format("{}: {} times for {} frames", path, t.size(), expected));
  }
  return t;
}

}  // namespace

Result<SequenceSummary> ProcessSequence(const std::string& input, const SequenceOptions& options,
                                        std::shared_ptr<const LandmarkModel> landmarks,
                                        const FaceModel& face_model,
                                        const SequenceProgress& progress) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("headpose: " + e);
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<CameraIntrinsics> calib;
  if (!options.calib_path.empty()) {
    auto k = LoadIntrinsics(options.calib_path);
    if (!k.ok()) return k.status();
    calib = *k;
  }
  std::vector<EgoPose> ego;
  if (!options.ego_path.empty()) {
    auto e = io::ReadEgoCsv(options.ego_path);
    if (!e.ok()) return e.status();
    ego = std::move(*e);
  }
  // Frames: image files or decoded video.
  std::vector<Frame> frames;
  std::error_code ec;
  if (fs::is_directory(input, ec)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(input, ec)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) return InvalidInput(input + ": no images in the folder");
    for (const auto& f : files) frames.push_back({0.0, f.filename().string(), f.string(), {}});
  } else if (fs::is_regular_file(input, ec)) {
    if (IsImageFile(input)) {
      frames.push_back({0.0, fs::path(input).filename().string(), input, {}});
    } else {
      cv::VideoCapture cap;
      {
        // FFmpeg, then GStreamer: the backends that read files. (CAP_ANY would also probe
        // camera backends, which leak in libusb.) Their own logging is silenced; a file they
        // cannot open is reported once below.
        setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);  // AV_LOG_QUIET, read when FFmpeg starts
        const auto level = cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
        try {
          if (!cap.open(input, cv::CAP_FFMPEG)) cap.open(input, cv::CAP_GSTREAMER);
        } catch (const cv::Exception&) {
        }
        cv::utils::logging::setLogLevel(level);
      }
      if (!cap.isOpened()) return InvalidInput(input + ": not an image or a video OpenCV can read");
      const double vfps = cap.get(cv::CAP_PROP_FPS);
      cv::Mat img;
      for (size_t n = 0; cap.read(img); ++n) {
        double t = cap.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
        if (options.fps > 0) {
          t = n / options.fps;
        } else if (!(std::isfinite(t) && t >= 0) || (n > 0 && t <= frames.back().t)) {
          t = vfps > 0 ? n / vfps : static_cast<double>(n);
        }
        frames.push_back({t, fmt::format("video frame {}", n), "", img.clone()});
      }
      if (frames.empty()) return InvalidInput(input + ": the video has no readable frames");
    }
  } else {
    return IoError(input + ": no such file or folder");
  }
  const bool from_files = !frames.front().file.empty();
  if (!options.times_path.empty()) {
    auto t = ReadTimes(options.times_path, frames.size());
    if (!t.ok()) return t.status();
    for (size_t i = 0; i < frames.size(); ++i) frames[i].t = (*t)[i];
  } else if (from_files) {
    const double fps = options.fps > 0 ? options.fps : 30.0;
    for (size_t i = 0; i < frames.size(); ++i) frames[i].t = i / fps;
  }
  // Fail early on a missing detector model.
  {
    auto probe = HeadPoseEstimator::Create(options.headpose, landmarks, face_model);
    if (!probe.ok()) return probe.status();
  }
  SequenceSummary sum;
  sum.frames = frames.size();
  sum.rows.resize(frames.size());
  std::vector<Eigen::Matrix3d> rotations(frames.size(), Eigen::Matrix3d::Identity());
  // Contiguous chunks per thread, so that each keeps its box from frame to frame.
  const int k = std::max(1, std::min<int>(options.threads, static_cast<int>(frames.size())));
  std::atomic<size_t> done{0};
  std::atomic<size_t> unreadable{0};
  std::mutex mu;
  Status error;
  auto run = [&](size_t begin, size_t end) {
    auto est = HeadPoseEstimator::Create(options.headpose, landmarks, face_model);
    if (!est.ok()) {
      std::lock_guard<std::mutex> lock(mu);
      error = est.status();
      return;
    }
    for (size_t i = begin; i < end; ++i) {
      HeadRow& row = sum.rows[i];
      row.t = frames[i].t;
      row.source = frames[i].source;
      cv::Mat img = frames[i].image;
      if (img.empty() && !frames[i].file.empty()) {
        try {
          img = cv::imread(frames[i].file, cv::IMREAD_UNCHANGED);
        } catch (const cv::Exception&) {
          img.release();
        }
        if (!img.empty() && img.depth() != CV_8U) {
          cv::Mat eight;
          img.convertTo(eight, CV_8U, img.depth() == CV_16U ? 1.0 / 256 : 1.0);
          img = eight;
        }
      }
      if (img.empty()) {
        row.failure = "unreadable image";
        ++unreadable;
      } else {
        const FrameResult r = (*est)->Process(img, calib ? &*calib : nullptr);
        if (r.ok) {
          row.ok = true;
          row.confidence = r.confidence;
          rotations[i] = r.pose.camera_from_head;
          row.angles = ToVehicleFrame(r.pose.camera_from_head, options.vehicle);
        } else {
          row.failure = r.failure;
        }
      }
      frames[i].image.release();
      const size_t d = done.fetch_add(1) + 1;
      if (progress) {
        std::lock_guard<std::mutex> lock(mu);
        progress(d, frames.size());
      }
    }
  };
  std::vector<std::thread> pool;
  const size_t chunk = (frames.size() + k - 1) / k;
  for (int i = 1; i < k; ++i) {
    const size_t b = std::min(frames.size(), i * chunk), e = std::min(frames.size(), b + chunk);
    pool.emplace_back(run, b, e);
  }
  run(0, std::min(frames.size(), chunk));
  for (auto& th : pool) th.join();
  if (!error.ok()) return error;
  sum.unreadable = unreadable.load();
  // Neutral offset.
  double neutral = options.vehicle.neutral_yaw_deg;
  if (std::isnan(neutral)) {
    if (ego.empty()) {
      neutral = 0.0;
    } else {
      std::vector<double> t, yaw;
      for (const HeadRow& r : sum.rows) {
        t.push_back(r.t);
        yaw.push_back(r.ok ? r.angles.yaw_deg : kNaN);
      }
      auto n = CalibrateNeutralYaw(t, yaw, ego, options.vehicle);
      if (!n.ok()) return n.status().WithContext(options.ego_path);
      neutral = *n;
      sum.neutral_calibrated = true;
    }
  }
  sum.neutral_yaw_deg = neutral;
  for (HeadRow& r : sum.rows) {
    if (!r.ok) continue;
    ++sum.with_face;
    r.angles.yaw_deg = WrapDeg(r.angles.yaw_deg - neutral);
  }
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

std::string FormatHeadCsv(const SequenceSummary& s) {
  const io::DriveFolderFormat format = io::DriveFolderFormat::HeadPose();
  std::string out(io::kHeadCsvHeader);
  for (const HeadRow& r : s.rows) {
    HeadSample h;  // a frame without a face: no angles, confidence 0
    h.t = r.t;
    h.confidence = 0.0;
    if (r.ok) {
      h.confidence = r.confidence;
      h.yaw_deg = r.angles.yaw_deg;
      h.pitch_deg = r.angles.pitch_deg;
      h.roll_deg = r.angles.roll_deg;
    }
    io::AppendHeadRow(h, format, &out);
  }
  return out;
}

}  // namespace heed::headpose
