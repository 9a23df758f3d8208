// The anchor of bench/headpose_bench.sh: a minimal head-pose pipeline on the same libraries as
// `heed headpose`, with nothing of heed in it. Per image: read the JPEG (grayscale), find the
// box (crop: the whole image; detect: BlazeFace front-128 through OpenCV DNN, the top-scoring
// anchor, its box as is), dlib's 68-point predictor once in that box, cv::solvePnP (iterative)
// on six landmarks of a generic face (nose tip, chin, eye corners, mouth corners). Writes
// image,yaw_deg,pitch_deg,roll_deg so that its output is used.
//
// Usage: heed_headpose_minimal crop|detect FOLDER OUT.csv [threads] [blazeface.onnx]
#include <dlib/image_processing.h>
#include <dlib/opencv/cv_image.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Row {
  bool ok = false;
  double yaw = 0, pitch = 0, roll = 0;
};

// BlazeFace front-128: 896 anchors, 16x16x2 at stride 8 then 8x8x6 at stride 16.
std::vector<cv::Point2f> Anchors() {
  std::vector<cv::Point2f> a;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x)
      for (int k = 0; k < 2; ++k) a.emplace_back((x + 0.5f) / 16, (y + 0.5f) / 16);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x)
      for (int k = 0; k < 6; ++k) a.emplace_back((x + 0.5f) / 8, (y + 0.5f) / 8);
  return a;
}

// The top-scoring BlazeFace box in pixels of `gray` (padded to a square), or an empty rect.
cv::Rect2d BlazeFaceBox(cv::dnn::Net& net, const std::vector<std::string>& outs,
                        const std::vector<cv::Point2f>& anchors, const cv::Mat& gray) {
  const int side = std::max(gray.cols, gray.rows);
  cv::Mat square(side, side, CV_8UC1, cv::Scalar::all(0));
  gray.copyTo(square(cv::Rect(0, 0, gray.cols, gray.rows)));
  cv::Mat small, rgb, input;
  cv::resize(square, small, cv::Size(128, 128), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, rgb, cv::COLOR_GRAY2RGB);
  rgb.convertTo(input, CV_32FC3, 2.0 / 255.0, -1.0);
  const int dims[] = {1, 128, 128, 3};
  net.setInput(cv::Mat(4, dims, CV_32F, input.data));
  std::vector<cv::Mat> o;
  net.forward(o, outs);
  int best = -1;
  float best_score = 0.0f;  // logit 0 = sigmoid 0.5
  for (int i = 0; i < 896; ++i) {
    const float s = i < 512 ? o[0].ptr<float>()[i] : o[1].ptr<float>()[i - 512];
    if (s > best_score) best_score = s, best = i;
  }
  if (best < 0) return {};
  const float* r =
      best < 512 ? o[2].ptr<float>() + best * 16 : o[3].ptr<float>() + (best - 512) * 16;
  const double cx = (anchors[best].x + r[0] / 128) * side,
               cy = (anchors[best].y + r[1] / 128) * side;
  const double w = r[2] / 128 * side, h = r[3] / 128 * side;
  return {cx - w / 2, cy - h / 2, w, h};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s crop|detect FOLDER OUT.csv [threads] [blazeface.onnx]\n",
                 argv[0]);
    return 2;
  }
  const bool detect = std::string(argv[1]) == "detect";
  const int threads = argc > 4 ? std::max(1, std::atoi(argv[4])) : 1;
  const std::string onnx = argc > 5 ? argv[5] : "";
  if (detect && onnx.empty()) {
    std::fprintf(stderr, "detect mode needs the BlazeFace ONNX file\n");
    return 2;
  }
  cv::setNumThreads(1);
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[2])) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  dlib::shape_predictor predictor;
  dlib::deserialize("/usr/share/dlib/shape_predictor_68_face_landmarks.dat") >> predictor;
  // A generic face (the usual six-point model, millimetres, y up, z toward the camera).
  const std::vector<cv::Point3d> model = {{0, 0, 0},        {0, -330, -65},     {-225, 170, -135},
                                          {225, 170, -135}, {-150, -150, -125}, {150, -150, -125}};
  const int idx[6] = {30, 8, 36, 45, 48, 54};
  const std::vector<cv::Point2f> anchors = Anchors();
  std::vector<Row> rows(files.size());
  std::atomic<size_t> next{0};
  auto work = [&]() {
    cv::dnn::Net net;
    const std::vector<std::string> outs = {"Identity:0", "Identity_1:0", "Identity_2:0",
                                           "Identity_3:0"};
    if (detect) net = cv::dnn::readNetFromONNX(onnx);
    for (size_t i; (i = next.fetch_add(1)) < files.size();) {
      const cv::Mat gray = cv::imread(files[i], cv::IMREAD_GRAYSCALE);
      if (gray.empty()) continue;
      cv::Rect2d box(0, 0, gray.cols, gray.rows);
      if (detect) {
        box = BlazeFaceBox(net, outs, anchors, gray);
        if (box.width <= 0) continue;
      }
      dlib::cv_image<unsigned char> img(gray);
      const dlib::full_object_detection shape =
          predictor(img, dlib::rectangle(std::lround(box.x), std::lround(box.y),
                                         std::lround(box.x + box.width - 1),
                                         std::lround(box.y + box.height - 1)));
      std::vector<cv::Point2d> pts;
      for (int k : idx) pts.emplace_back(shape.part(k).x(), shape.part(k).y());
      const double f = gray.cols;
      const cv::Matx33d cam(f, 0, gray.cols / 2.0, 0, f, gray.rows / 2.0, 0, 0, 1);
      cv::Mat rvec, tvec;
      if (!cv::solvePnP(model, pts, cam, cv::noArray(), rvec, tvec)) continue;
      cv::Matx33d rm;
      cv::Rodrigues(rvec, rm);
      Row& r = rows[i];
      r.ok = true;
      r.pitch = std::atan2(rm(2, 1), rm(2, 2)) * 180 / CV_PI;
      r.yaw = std::asin(std::clamp(-rm(2, 0), -1.0, 1.0)) * 180 / CV_PI;
      r.roll = std::atan2(rm(1, 0), rm(0, 0)) * 180 / CV_PI;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  FILE* out = std::fopen(argv[3], "w");
  if (out == nullptr) return 1;
  std::fprintf(out, "image,yaw_deg,pitch_deg,roll_deg\n");
  for (size_t i = 0; i < files.size(); ++i) {
    const Row& r = rows[i];
    if (r.ok) {
      std::fprintf(out, "%s,%.3f,%.3f,%.3f\n", files[i].c_str(), r.yaw, r.pitch, r.roll);
    } else {
      std::fprintf(out, "%s,,,\n", files[i].c_str());
    }
  }
  return std::fclose(out) == 0 ? 0 : 1;
}
