// A face found in an image: a box in pixels, a confidence and, for BlazeFace, six key points.
#pragma once

#include <array>
#include <vector>

namespace heed::headpose {

struct Point2 {
  double x = 0.0;
  double y = 0.0;
};

struct FaceBox {
  double cx = 0.0;  // centre, pixels
  double cy = 0.0;
  double w = 0.0;  // width and height, pixels
  double h = 0.0;
  double score = 0.0;  // detector confidence in [0, 1]
  // BlazeFace key points (right eye, left eye, nose tip, mouth, right ear, left ear; "right" is
  // the subject's right, on the image's left). Empty for detectors without key points.
  std::vector<Point2> keypoints;

  double left() const { return cx - w / 2; }
  double top() const { return cy - h / 2; }
  double area() const { return w * h; }
};

double IntersectionOverUnion(const FaceBox& a, const FaceBox& b);

// Picks the face to analyse among several: the largest confident box, ties (within 20 % of the
// largest area) broken toward the image centre. Returns -1 when `faces` is empty.
int PickMainFace(const std::vector<FaceBox>& faces, int image_width, int image_height);

}  // namespace heed::headpose
