#include "heed/headpose/blazeface.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

namespace heed::headpose {
namespace {

TEST(BlazeFace, AnchorsFollowMediaPipeLayout) {
  const std::vector<Point2> a = BlazeFaceAnchors();
  ASSERT_EQ(a.size(), 896u);
  // Layer 1: 16x16 cells, 2 anchors each, stride 8 -> first centre at 4/128.
  EXPECT_DOUBLE_EQ(a[0].x, 0.5 / 16);
  EXPECT_DOUBLE_EQ(a[1].x, 0.5 / 16);
  EXPECT_DOUBLE_EQ(a[2].x, 1.5 / 16);
  EXPECT_DOUBLE_EQ(a[32].y, 1.5 / 16);  // second row
  // Layer 2: 8x8 cells, 6 anchors each.
  EXPECT_DOUBLE_EQ(a[512].x, 0.5 / 8);
  EXPECT_DOUBLE_EQ(a[517].x, 0.5 / 8);
  EXPECT_DOUBLE_EQ(a[518].x, 1.5 / 8);
  EXPECT_DOUBLE_EQ(a[895].x, 7.5 / 8);
  EXPECT_DOUBLE_EQ(a[895].y, 7.5 / 8);
}

TEST(BlazeFace, DecodesSyntheticTensor) {
  std::vector<float> scores(896, -10.0f), regs(896 * 16, 0.0f);
  const int i = 600;  // a layer-2 anchor
  const Point2 anchor = BlazeFaceAnchors()[i];
  scores[i] = 2.0f;  // sigmoid 0.881
  float* r = &regs[static_cast<size_t>(i) * 16];
  r[0] = 6.4f;    // +0.05 in x
  r[1] = -12.8f;  // -0.1 in y
  r[2] = 32.0f;   // width 0.25
  r[3] = 38.4f;   // height 0.3
  r[4] = -8.0f;   // first key point
  r[5] = 4.0f;
  const auto boxes = DecodeBlazeFace(scores.data(), regs.data(), 896, 0.5);
  ASSERT_EQ(boxes.size(), 1u);
  EXPECT_NEAR(boxes[0].score, 1.0 / (1.0 + std::exp(-2.0)), 1e-9);
  EXPECT_NEAR(boxes[0].cx, anchor.x + 0.05, 1e-6);
  EXPECT_NEAR(boxes[0].cy, anchor.y - 0.1, 1e-6);
  EXPECT_NEAR(boxes[0].w, 0.25, 1e-6);
  EXPECT_NEAR(boxes[0].h, 0.3, 1e-6);
  ASSERT_EQ(boxes[0].keypoints.size(), 6u);
  EXPECT_NEAR(boxes[0].keypoints[0].x, anchor.x - 8.0 / 128, 1e-6);
  EXPECT_NEAR(boxes[0].keypoints[0].y, anchor.y + 4.0 / 128, 1e-6);
  // Below the threshold nothing comes out.
  EXPECT_TRUE(DecodeBlazeFace(scores.data(), regs.data(), 896, 0.9).empty());
}

FaceBox Box(double cx, double cy, double w, double score) {
  FaceBox b;
  b.cx = cx;
  b.cy = cy;
  b.w = b.h = w;
  b.score = score;
  b.keypoints = {{cx, cy}};
  return b;
}

TEST(BlazeFace, WeightedNmsBlendsOverlapsAndKeepsOthers) {
  // Two overlapping boxes (IoU 0.67) blend with weights 0.9 and 0.6; a far box stays apart.
  const auto out = WeightedNms(
      {Box(0.5, 0.5, 0.2, 0.6), Box(0.52, 0.5, 0.2, 0.9), Box(0.1, 0.1, 0.1, 0.7)}, 0.3);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[0].score, 0.9);
  EXPECT_NEAR(out[0].cx, (0.52 * 0.9 + 0.5 * 0.6) / 1.5, 1e-12);
  EXPECT_NEAR(out[0].keypoints[0].x, (0.52 * 0.9 + 0.5 * 0.6) / 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(out[1].score, 0.7);
  EXPECT_DOUBLE_EQ(out[1].cx, 0.1);
}

TEST(BlazeFace, IouAndMainFace) {
  EXPECT_NEAR(IntersectionOverUnion(Box(0, 0, 2, 1), Box(1, 0, 2, 1)), 2.0 / 6.0, 1e-12);
  EXPECT_EQ(IntersectionOverUnion(Box(0, 0, 1, 1), Box(5, 5, 1, 1)), 0.0);
  // The largest face wins; among similar sizes the most central one.
  EXPECT_EQ(PickMainFace({Box(10, 10, 50, 0.99), Box(200, 200, 100, 0.6)}, 400, 400), 1);
  EXPECT_EQ(PickMainFace({Box(10, 10, 100, 0.99), Box(210, 190, 95, 0.6)}, 400, 400), 1);
  EXPECT_EQ(PickMainFace({}, 400, 400), -1);
}

TEST(BlazeFace, MissingModelIsAClearError) {
  BlazeFaceOptions o;
  o.model_path = "/nonexistent/blazeface.onnx";
  auto d = BlazeFaceDetector::Create(o);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("/nonexistent/blazeface.onnx"), std::string::npos);
  o.score_threshold = 2.0;
  EXPECT_FALSE(BlazeFaceDetector::Create(o).ok());
}

TEST(BlazeFace, FindsNoFaceInAFlatImage) {
  auto d = BlazeFaceDetector::Create({});
  ASSERT_TRUE(d.ok()) << d.status().message();
  const cv::Mat gray(240, 320, CV_8UC3, cv::Scalar::all(128));
  EXPECT_TRUE((*d)->Detect(gray).empty());
  EXPECT_TRUE((*d)->Detect(cv::Mat()).empty());
}

}  // namespace
}  // namespace heed::headpose
