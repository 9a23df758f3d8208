#include "heed/perception/yolo.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

namespace heed::perception {

std::string YoloOptions::Validate() const {
  if (input_size < 32 || input_size % 32 != 0) return "input_size must be a multiple of 32";
  if (!(score_threshold > 0 && score_threshold < 1)) return "score_threshold must be in (0, 1)";
  if (!(nms_iou > 0 && nms_iou <= 1)) return "nms_iou must be in (0, 1]";
  return {};
}

std::vector<Detection2D> DecodeYolo(const float* d, int rows, int cols, YoloLayout layout,
                                    int input_size, double score_threshold) {
  std::vector<Detection2D> out;
  auto push = [&](double cx, double cy, double w, double h, int cls, double score) {
    if (!(score >= score_threshold) || !(w > 0 && h > 0)) return;
    out.push_back({cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, cls, score});
  };
  if (layout == YoloLayout::kV8) {
    // rows = 4 + C attributes, cols = N candidates.
    const int classes = rows - 4;
    for (int n = 0; n < cols; ++n) {
      int best = -1;
      double s = 0;
      for (int c = 0; c < classes; ++c) {
        const double v = d[static_cast<size_t>(4 + c) * cols + n];
        if (v > s) {
          s = v;
          best = c;
        }
      }
      if (best < 0) continue;
      push(d[n], d[static_cast<size_t>(cols) + n], d[2 * static_cast<size_t>(cols) + n],
           d[3 * static_cast<size_t>(cols) + n], best, s);
    }
    return out;
  }
  const int classes = cols - 5;
  const double scale = layout == YoloLayout::kDarknet ? input_size : 1.0;
  for (int r = 0; r < rows; ++r) {
    const float* p = d + static_cast<size_t>(r) * cols;
    int best = -1;
    double s = 0;
    for (int c = 0; c < classes; ++c) {
      if (p[5 + c] > s) {
        s = p[5 + c];
        best = c;
      }
    }
    if (best < 0) continue;
    push(p[0] * scale, p[1] * scale, p[2] * scale, p[3] * scale, best, s * p[4]);
  }
  return out;
}

namespace {
double Iou(const Detection2D& a, const Detection2D& b) {
  const double ix = std::max(0.0, std::min(a.x2, b.x2) - std::max(a.x1, b.x1));
  const double iy = std::max(0.0, std::min(a.y2, b.y2) - std::max(a.y1, b.y1));
  const double inter = ix * iy;
  const double uni = (a.x2 - a.x1) * (a.y2 - a.y1) + (b.x2 - b.x1) * (b.y2 - b.y1) - inter;
  return uni > 0 ? inter / uni : 0.0;
}
}  // namespace

std::vector<Detection2D> NonMaximumSuppression(std::vector<Detection2D> boxes, double iou) {
  std::stable_sort(boxes.begin(), boxes.end(),
                   [](const Detection2D& a, const Detection2D& b) { return a.score > b.score; });
  std::vector<Detection2D> kept;
  for (const Detection2D& b : boxes) {
    bool suppressed = false;
    for (const Detection2D& k : kept) {
      if (k.class_id == b.class_id && Iou(k, b) > iou) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(b);
  }
  return kept;
}

ObjectClass CocoToObjectClass(int id) {
  switch (id) {
    case 0:
      return ObjectClass::kPedestrian;
    case 1:
      return ObjectClass::kCyclist;
    case 2:
    case 3:
    case 5:
    case 7:
      return ObjectClass::kVehicle;
    default:
      return ObjectClass::kUnknown;
  }
}

struct YoloDetector::Impl {
  YoloOptions options;
  cv::dnn::Net net;
  bool darknet = false;
};

YoloDetector::YoloDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
YoloDetector::~YoloDetector() = default;

Result<std::unique_ptr<YoloDetector>> YoloDetector::Create(const YoloOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("yolo: " + e);
  const bool darknet = !options.cfg_path.empty() || !options.weights_path.empty();
  if (!darknet && options.onnx_path.empty()) {
    return InvalidInput(
        "no 2D detector model configured: give a Darknet model (--yolo-cfg FILE --yolo-weights "
        "FILE, e.g. YOLOv4-tiny) or an ONNX export (--yolo-onnx FILE); heed ships no weights");
  }
  if (darknet && (options.cfg_path.empty() || options.weights_path.empty())) {
    return InvalidInput("yolo: a Darknet model needs both --yolo-cfg and --yolo-weights");
  }
  for (const std::string& p : {options.cfg_path, options.weights_path, options.onnx_path}) {
    if (!p.empty() && !std::filesystem::is_regular_file(p)) return IoError(p + ": no such file");
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->darknet = darknet;
  try {
    impl->net = darknet ? cv::dnn::readNetFromDarknet(options.cfg_path, options.weights_path)
                        : cv::dnn::readNetFromONNX(options.onnx_path);
  } catch (const cv::Exception& e) {
    return InvalidInput((darknet ? options.cfg_path : options.onnx_path) +
                        ": cannot load the model: " + e.what());
  }
  if (impl->net.empty()) return InvalidInput("yolo: the model is empty");
  return std::unique_ptr<YoloDetector>(new YoloDetector(std::move(impl)));
}

std::vector<Detection2D> YoloDetector::Detect(const cv::Mat& image) {
  if (image.empty()) return {};
  const int s = impl_->options.input_size;
  // Letterbox: scale the longer side to s, pad the rest.
  const double f = static_cast<double>(s) / std::max(image.cols, image.rows);
  cv::Mat resized, boxed(s, s, CV_8UC3, cv::Scalar::all(114));
  cv::Mat bgr = image;
  if (image.channels() == 1) cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  cv::resize(bgr, resized, cv::Size(), f, f);
  resized.copyTo(boxed(cv::Rect(0, 0, resized.cols, resized.rows)));
  const cv::Mat blob = cv::dnn::blobFromImage(boxed, 1.0 / 255, cv::Size(s, s), cv::Scalar(), true);
  impl_->net.setInput(blob);
  std::vector<cv::Mat> outs;
  impl_->net.forward(outs, impl_->net.getUnconnectedOutLayersNames());
  std::vector<Detection2D> all;
  for (const cv::Mat& o : outs) {
    const YoloLayout layout = impl_->darknet ? YoloLayout::kDarknet : impl_->options.onnx_layout;
    cv::Mat m = o;
    if (m.dims == 3) m = m.reshape(1, m.size[1]);
    auto d = DecodeYolo(m.ptr<float>(), m.rows, m.cols, layout, s, impl_->options.score_threshold);
    all.insert(all.end(), d.begin(), d.end());
  }
  auto kept = NonMaximumSuppression(std::move(all), impl_->options.nms_iou);
  for (Detection2D& d : kept) {
    d.x1 = std::clamp(d.x1 / f, 0.0, static_cast<double>(image.cols));
    d.x2 = std::clamp(d.x2 / f, 0.0, static_cast<double>(image.cols));
    d.y1 = std::clamp(d.y1 / f, 0.0, static_cast<double>(image.rows));
    d.y2 = std::clamp(d.y2 / f, 0.0, static_cast<double>(image.rows));
  }
  return kept;
}

}  // namespace heed::perception
