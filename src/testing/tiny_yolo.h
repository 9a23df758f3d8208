// A tiny real Darknet YOLO model for tests (no weights can be downloaded here): a 32 x 32 input,
// an 8 x 8 max-pool to a 4 x 4 grid, a 1 x 1 convolution whose weights are zero and whose biases
// make every cell and anchor say "car" (COCO class 2) with score ~1, and a [yolo] layer with
// anchors 10x14, 23x27, 37x58 (network pixels). So each detection is a cell centre with an
// anchor's size: known answers for the whole OpenCV DNN path.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "src/testing/test_util.h"

namespace heed::testing {

// Writes tiny.cfg and tiny.weights into `dir`; returns their paths.
inline std::pair<std::string, std::string> WriteTinyYolo(const ScratchDir& dir) {
  const std::string cfg = dir.Write("tiny.cfg",
                                    "[net]\nwidth=32\nheight=32\nchannels=3\n\n"
                                    "[maxpool]\nsize=8\nstride=8\n\n"
                                    "[convolutional]\nfilters=255\nsize=1\nstride=1\npad=0\n"
                                    "activation=linear\n\n"
                                    "[yolo]\nmask=0,1,2\nanchors=10,14, 23,27, 37,58\n"
                                    "classes=80\nnum=3\n");
  std::string w;
  auto put = [&w](const void* p, size_t n) { w.append(static_cast<const char*>(p), n); };
  const int header[3] = {0, 2, 0};  // major, minor, revision: version 0.2 has a 64-bit `seen`
  const unsigned long long seen = 0;
  put(header, sizeof(header));
  put(&seen, sizeof(seen));
  std::vector<float> bias(255, 0.0f);
  for (int a = 0; a < 3; ++a) {
    bias[a * 85 + 4] = 10.0f;  // objectness
    for (int c = 0; c < 80; ++c) bias[a * 85 + 5 + c] = c == 2 ? 10.0f : -10.0f;
  }
  put(bias.data(), bias.size() * sizeof(float));
  const std::vector<float> weights(255 * 3, 0.0f);  // filters x channels x 1 x 1
  put(weights.data(), weights.size() * sizeof(float));
  return {cfg, dir.Write("tiny.weights", w)};
}

}  // namespace heed::testing
