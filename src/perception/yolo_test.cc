#include "heed/perception/yolo.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <vector>

#include "src/testing/test_util.h"
#include "src/testing/tiny_yolo.h"

namespace heed::perception {
namespace {

TEST(Yolo, DecodesDarknetRows) {
  // Two rows, 3 classes: [cx, cy, w, h, objectness, c0, c1, c2], normalised.
  const std::vector<float> t = {0.5f, 0.5f, 0.25f, 0.5f, 0.9f, 0.1f, 0.8f, 0.05f,
                                0.1f, 0.1f, 0.1f,  0.1f, 0.2f, 0.9f, 0.0f, 0.0f};
  const auto d = DecodeYolo(t.data(), 2, 8, YoloLayout::kDarknet, 416, 0.25);
  ASSERT_EQ(d.size(), 1u);  // the second: 0.2 * 0.9 = 0.18 < 0.25
  EXPECT_EQ(d[0].class_id, 1);
  EXPECT_NEAR(d[0].score, 0.72, 1e-6);
  EXPECT_NEAR(d[0].x1, 416 * (0.5 - 0.125), 1e-3);
  EXPECT_NEAR(d[0].y2, 416 * (0.5 + 0.25), 1e-3);
}

TEST(Yolo, DecodesV5AndV8Layouts) {
  const std::vector<float> v5 = {100, 200, 40, 80, 0.5f, 0.9f, 0.2f};
  auto a = DecodeYolo(v5.data(), 1, 7, YoloLayout::kV5, 640, 0.25);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_NEAR(a[0].x1, 80, 1e-6);
  EXPECT_NEAR(a[0].score, 0.45, 1e-6);
  // v8: attributes x candidates; two candidates, two classes.
  const std::vector<float> v8 = {100,  300,    // cx
                                 200,  50,     // cy
                                 40,   10,     // w
                                 80,   20,     // h
                                 0.1f, 0.3f,   // class 0
                                 0.7f, 0.1f};  // class 1
  auto b = DecodeYolo(v8.data(), 6, 2, YoloLayout::kV8, 640, 0.25);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].class_id, 1);
  EXPECT_NEAR(b[0].score, 0.7, 1e-6);
  EXPECT_EQ(b[1].class_id, 0);
  EXPECT_NEAR(b[1].x2, 305, 1e-6);
}

TEST(Yolo, NmsSuppressesOverlapsWithinAClassOnly) {
  std::vector<Detection2D> boxes = {{0, 0, 10, 10, 2, 0.9},
                                    {1, 1, 11, 11, 2, 0.8},
                                    {1, 1, 11, 11, 0, 0.7},
                                    {50, 50, 60, 60, 2, 0.6}};
  const auto kept = NonMaximumSuppression(boxes, 0.45);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_DOUBLE_EQ(kept[0].score, 0.9);
  EXPECT_EQ(kept[1].class_id, 0);  // other class, kept
  EXPECT_DOUBLE_EQ(kept[2].score, 0.6);
}

TEST(Yolo, CocoClasses) {
  EXPECT_EQ(CocoToObjectClass(0), ObjectClass::kPedestrian);
  EXPECT_EQ(CocoToObjectClass(1), ObjectClass::kCyclist);
  EXPECT_EQ(CocoToObjectClass(2), ObjectClass::kVehicle);
  EXPECT_EQ(CocoToObjectClass(7), ObjectClass::kVehicle);
  EXPECT_EQ(CocoToObjectClass(16), ObjectClass::kUnknown);
}

// The whole OpenCV DNN path on a real (tiny) Darknet model: load, letterbox, forward, decode, NMS,
// back to image pixels. A 128 x 64 image is scaled by 1/4 into the top of the 32 x 32 input, so
// the first cell (centre 4, 4) with the first anchor (10 x 14) is the box (-1, -3)-(9, 11) in the
// network, (0, 0)-(36, 44) in the image after clamping; the next cell to the right 28-68.
TEST(Yolo, TinyDarknetModelKnownBoxes) {
  testing::ScratchDir dir;
  const auto [cfg, weights] = testing::WriteTinyYolo(dir);
  YoloOptions o;
  o.cfg_path = cfg;
  o.weights_path = weights;
  o.input_size = 32;
  auto det = YoloDetector::Create(o);
  ASSERT_TRUE(det.ok()) << det.status().message();
  const cv::Mat image(64, 128, CV_8UC3, cv::Scalar(40, 80, 120));
  const std::vector<Detection2D> d = (*det)->Detect(image);
  ASSERT_FALSE(d.empty());
  auto has = [&](double x1, double y1, double x2, double y2) {
    for (const Detection2D& x : d) {
      if (std::abs(x.x1 - x1) < 0.5 && std::abs(x.y1 - y1) < 0.5 && std::abs(x.x2 - x2) < 0.5 &&
          std::abs(x.y2 - y2) < 0.5) {
        return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(has(0, 0, 36, 44));
  EXPECT_TRUE(has(28, 0, 68, 44));
  for (const Detection2D& x : d) {
    EXPECT_EQ(x.class_id, 2);
    EXPECT_GT(x.score, 0.99);
    EXPECT_GE(x.x1, 0);
    EXPECT_LE(x.x2, 128);
    EXPECT_LE(x.y2, 64);
  }
  // An empty image gives nothing rather than a crash.
  EXPECT_TRUE((*det)->Detect(cv::Mat()).empty());
}

TEST(Yolo, badarg) {
  auto none = YoloDetector::Create({});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no 2D detector model configured"), std::string::npos);
  YoloOptions half;
  half.cfg_path = "x.cfg";
  EXPECT_NE(YoloDetector::Create(half).status().message().find("both"), std::string::npos);
  YoloOptions missing;
  missing.onnx_path = "/nonexistent/yolo.onnx";
  EXPECT_NE(YoloDetector::Create(missing).status().message().find("/nonexistent/yolo.onnx"),
            std::string::npos);
  testing::ScratchDir dir;
  YoloOptions junk;
  junk.onnx_path = dir.Write("junk.onnx", "not a model");
  auto j = YoloDetector::Create(junk);
  ASSERT_FALSE(j.ok());
  EXPECT_NE(j.status().message().find("cannot load"), std::string::npos) << j.status().message();
  YoloOptions bad;
  bad.input_size = 100;
  EXPECT_FALSE(YoloDetector::Create(bad).ok());
}

}  // namespace
}  // namespace heed::perception
