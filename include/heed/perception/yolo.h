// A 2D detector hook: YOLO through OpenCV DNN, from a Darknet model (YOLOv4-tiny .cfg +
// .weights) or an ONNX export (YOLOv5-style [1, N, 5 + C] or YOLOv8-style [1, 4 + C, N]) that
// the user supplies -- no weights ship with heed and none can be downloaded here. Output
// decoding and non-maximum suppression are plain functions, tested on synthetic tensors.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace cv {
class Mat;
}

namespace heed::perception {

enum class YoloLayout {
  kDarknet,  // rows [cx, cy, w, h, objectness, class scores...], normalised to [0, 1]
  kV5,       // rows [cx, cy, w, h, objectness, class scores...], input pixels
  kV8,       // columns [cx, cy, w, h, class scores...], input pixels (no objectness)
};

struct YoloOptions {
  std::string cfg_path;      // Darknet .cfg (with weights_path)
  std::string weights_path;  // Darknet .weights
  std::string onnx_path;     // or an ONNX model
  YoloLayout onnx_layout = YoloLayout::kV8;
  int input_size = 416;  // square network input, pixels
  double score_threshold = 0.25;
  double nms_iou = 0.45;
  std::string Validate() const;
};

struct Detection2D {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;  // pixels of the original image
  int class_id = 0;                       // index in the model's class list (COCO for stock)
  double score = 0.0;
};

// Rows of one output tensor (`rows` x `cols` floats, row-major as OpenCV returns them; for
// kV8 pass the tensor as is, [4 + C] x N). Boxes are in network-input pixels.
std::vector<Detection2D> DecodeYolo(const float* data, int rows, int cols, YoloLayout layout,
                                    int input_size, double score_threshold);

// Greedy non-maximum suppression per class.
std::vector<Detection2D> NonMaximumSuppression(std::vector<Detection2D> boxes, double iou);

// COCO class ids heed tracks: person -> pedestrian, bicycle -> cyclist, car / motorcycle / bus /
// truck -> vehicle, anything else unknown.
ObjectClass CocoToObjectClass(int class_id);

class YoloDetector {
 public:
  // Fails with a clear message when no model is configured or it cannot be loaded.
  static Result<std::unique_ptr<YoloDetector>> Create(const YoloOptions& options);
  ~YoloDetector();
  // Detections in image pixels (letterboxed to the square input and mapped back).
  std::vector<Detection2D> Detect(const cv::Mat& image);

 private:
  struct Impl;
  explicit YoloDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace heed::perception
