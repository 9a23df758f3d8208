// The head-pose stage for recordings' camera topics (docs/method.md M10 head.images), exported by
// the vision plugin as `heed_image_head_factory` (recording/image_head.h). Frames are processed
// as they arrive, one estimator in time order (as `heed headpose --threads 1` on an image
// folder), so the memory stays bounded by one frame.
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "heed/core/angles.h"
#include "heed/headpose/estimator.h"
#include "heed/headpose/landmarks.h"
#include "heed/headpose/pose.h"
#include "heed/headpose/sequence.h"
#include "heed/ingest/image_head.h"

namespace heed::cli {
namespace {

using ingest::ImageFrame;

Result<double> Number(const std::string& key, const std::string& v) {
  try {
    size_t pos = 0;
    const double d = std::stod(v, &pos);
    if (pos == v.size() && std::isfinite(d)) return d;
  } catch (const std::exception&) {
  }
  return InvalidInput(fmt::format("headpose option '{}': '{}' is not a number", key, v));
}

// The frame as OpenCV reads the same image from a file (imread IMREAD_UNCHANGED, 16-bit scaled to
// 8 bits as `heed headpose` does).
Result<cv::Mat> ToMat(const ImageFrame& f) {
  cv::Mat img;
  if (f.compressed) {
    const cv::Mat buf(1, static_cast<int>(f.data.size()), CV_8UC1,
                      const_cast<uint8_t*>(f.data.data()));
    try {
      img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
      img.release();
    }
    if (img.empty()) {
      return InvalidInput(fmt::format("compressed image (format '{}') cannot be decoded", f.format));
    }
  } else {
    int type = -1, bytes_pp = 0;
    const std::string_view e = f.encoding;
    if (e == "mono8" || e == "8UC1") {
      type = CV_8UC1, bytes_pp = 1;
    } else if (e == "mono16" || e == "16UC1") {
      type = CV_16UC1, bytes_pp = 2;
    } else if (e == "rgb8" || e == "bgr8" || e == "8UC3") {
      type = CV_8UC3, bytes_pp = 3;
    } else if (e == "bgra8" || e == "rgba8" || e == "8UC4") {
      type = CV_8UC4, bytes_pp = 4;
    } else {
      return InvalidInput(fmt::format("image encoding '{}' is not mono8, mono16, rgb8, bgr8 or "
                                      "bgra8",
                                      e));
    }
    const uint64_t row = uint64_t{f.width} * static_cast<uint64_t>(bytes_pp);
    if (f.width == 0 || f.height == 0 || f.step < row ||
        uint64_t{f.step} * f.height > f.data.size()) {
      return InvalidInput(fmt::format("image {}x{} step {} does not fit its {} data bytes", f.width,
                                      f.height, f.step, f.data.size()));
    }
    const cv::Mat view(static_cast<int>(f.height), static_cast<int>(f.width), type,
                       const_cast<uint8_t*>(f.data.data()), f.step);
    img = view.clone();
    if (type == CV_16UC1 && f.big_endian) {
      for (int r = 0; r < img.rows; ++r) {
        auto* p = img.ptr<uint16_t>(r);
        for (int c = 0; c < img.cols; ++c) p[c] = static_cast<uint16_t>((p[c] >> 8) | (p[c] << 8));
      }
    }
    if (e == "rgb8") cv::cvtColor(img, img, cv::COLOR_RGB2BGR);
    if (e == "rgba8") cv::cvtColor(img, img, cv::COLOR_RGBA2BGRA);
  }
  if (img.depth() != CV_8U) {
    cv::Mat eight;
    img.convertTo(eight, CV_8U, img.depth() == CV_16U ? 1.0 / 256 : 1.0);
    img = eight;
  }
  return img;
}

class PluginEstimator : public ingest::ImageHeadEstimator {
 public:
  static Result<std::unique_ptr<ingest::ImageHeadEstimator>> Create(
      const std::map<std::string, std::string>& raw) {
    auto p = std::unique_ptr<PluginEstimator>(new PluginEstimator());
    headpose::HeadPoseOptions& o = p->options_;
    std::string face_model;
    for (const auto& [k0, v] : raw) {
      std::string k = k0;
      for (char& c : k) c = c == '_' ? '-' : c;
      if (k == "mode") {
        auto m = headpose::ParseHeadMode(v);
        if (!m.ok()) return m.status();
        o.mode = *m;
      } else if (k == "solver") {
        auto s = headpose::ParsePoseSolver(v);
        if (!s.ok()) return s.status();
        o.solver = *s;
      } else if (k == "detector") {
        auto d = headpose::ParseDetectorKind(v);
        if (!d.ok()) return d.status();
        o.detector = *d;
      } else if (k == "blazeface-model") {
        o.blazeface.model_path = v;
      } else if (k == "face-model") {
        face_model = v;
      } else if (k == "clahe") {
        o.clahe = v == "true" || v == "1" || v == "yes";
      } else if (k == "focal-factor") {
        auto d = Number(k, v);
        if (!d.ok()) return d.status();
        o.detect_focal_factor = o.crop_focal_factor = *d;
      } else if (k == "calib") {
        auto c = headpose::LoadIntrinsics(v);
        if (!c.ok()) return c.status();
        p->calib_ = *c;
      } else if (k == "camera-yaw" || k == "camera-pitch" || k == "neutral-yaw") {
        auto d = Number(k, v);
        if (!d.ok()) return d.status();
        (k == "camera-yaw"     ? p->vehicle_.camera_yaw_deg
         : k == "camera-pitch" ? p->vehicle_.camera_pitch_deg
                               : p->vehicle_.neutral_yaw_deg) = *d;
      } else {
        return InvalidInput(fmt::format(
            "headpose option '{}' is unknown (mode, solver, detector, blazeface-model, "
            "face-model, clahe, focal-factor, calib, camera-yaw, camera-pitch, neutral-yaw)",
            k0));
      }
    }
    if (std::string e = o.Validate(); !e.empty()) return InvalidInput("headpose: " + e);
    if (face_model.empty()) {
      p->face_ = headpose::DefaultFaceModel();
    } else {
      auto f = headpose::LoadFaceModel(face_model);
      if (!f.ok()) return f.status();
      p->face_ = *f;
    }
    auto lm = headpose::LandmarkModel::Load(headpose::DefaultShapePredictorPath());
    if (!lm.ok()) return lm.status();
    auto est = headpose::HeadPoseEstimator::Create(o, *lm, *p->face_);
    if (!est.ok()) return est.status();
    p->est_ = std::move(*est);
    return std::unique_ptr<ingest::ImageHeadEstimator>(std::move(p));
  }

  Status Push(const ImageFrame& f) override {
    auto img = ToMat(f);
    HeadSample h;
    h.t = f.t;
    h.confidence = 0.0;
    if (!img.ok()) return img.status();
    const headpose::FrameResult r = est_->Process(*img, calib_ ? &*calib_ : nullptr);
    if (r.ok) {
      const headpose::VehicleAngles a = headpose::ToVehicleFrame(r.pose.camera_from_head, vehicle_);
      h.yaw_deg = WrapDeg(a.yaw_deg - vehicle_.neutral_yaw_deg);
      h.pitch_deg = a.pitch_deg;
      h.roll_deg = a.roll_deg;
      h.confidence = r.confidence;
    }
    samples_.push_back(h);
    return Status::Ok();
  }

  Result<std::vector<HeadSample>> Finish() override { return std::move(samples_); }

 private:
  PluginEstimator() = default;
  headpose::HeadPoseOptions options_;
  headpose::VehicleFrameOptions vehicle_;
  std::optional<headpose::CameraIntrinsics> calib_;
  std::optional<headpose::FaceModel> face_;
  std::unique_ptr<headpose::HeadPoseEstimator> est_;
  std::vector<HeadSample> samples_;
};

Result<std::unique_ptr<ingest::ImageHeadEstimator>> CreatePluginEstimator(
    const std::map<std::string, std::string>& options) {
  return PluginEstimator::Create(options);
}

}  // namespace
}  // namespace heed::cli

extern "C" __attribute__((visibility("default"))) heed::ingest::ImageHeadFactory
heed_image_head_factory() {
  return &heed::cli::CreatePluginEstimator;
}
