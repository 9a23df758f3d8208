// The hook through which `head.images` (docs/method.md M10) reaches the head-pose stage. That stage
// needs OpenCV and dlib, which live only in the vision plugin (libheed_vision.so); the plugin
// exports `heed_image_head_factory`, and the CLI installs it here when the topic map has
// head.images, so heed_ingest itself never links OpenCV.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::ingest {

// One camera frame as the recording holds it (valid only during the call).
struct ImageFrame {
  double t = 0.0;
  bool compressed = false;      // sensor_msgs/CompressedImage: `format` + encoded `data`
  std::string_view encoding;    // Image: mono8, mono16, rgb8, bgr8, bgra8
  std::string_view format;      // CompressedImage: "jpeg", "png", "bgr8; jpeg compressed ..."
  uint32_t width = 0, height = 0, step = 0;
  bool big_endian = false;
  std::span<const uint8_t> data;
};

// Frames in time order in, head samples (vehicle frame, as head.csv) out.
class ImageHeadEstimator {
 public:
  virtual ~ImageHeadEstimator() = default;
  // Errors (an encoding it cannot read) are returned as they are; the caller adds the topic
  // and message index.
  virtual Status Push(const ImageFrame& frame) = 0;
  virtual Result<std::vector<HeadSample>> Finish() = 0;
};

// `options`: the topic map's head.headpose (the options of `heed headpose`, without "--").
using ImageHeadFactory = Result<std::unique_ptr<ImageHeadEstimator>> (*)(
    const std::map<std::string, std::string>& options);

void SetImageHeadFactory(ImageHeadFactory factory);
ImageHeadFactory GetImageHeadFactory();  // null until the vision plugin is installed

}  // namespace heed::ingest
