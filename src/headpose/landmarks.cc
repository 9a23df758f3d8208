#include "heed/headpose/landmarks.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>

namespace heed::headpose {

namespace {
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
}  // namespace

FaceBox BoxMapping::Apply(const FaceBox& s) const {
  FaceBox d = s;
  d.cx = s.cx + dx * s.w;
  d.cy = s.cy + dy * s.h;
  d.w = d.h = scale * s.w;
  return d;
}

BoxMapping FitBoxMapping(const std::vector<FaceBox>& source, const std::vector<FaceBox>& target) {
  std::vector<double> dx, dy, sc;
  for (size_t i = 0; i < source.size() && i < target.size(); ++i) {
    dx.push_back((target[i].cx - source[i].cx) / source[i].w);
    dy.push_back((target[i].cy - source[i].cy) / source[i].h);
    sc.push_back(target[i].w / source[i].w);
  }
  BoxMapping m;
  if (dx.empty()) return m;
  m.dx = Median(dx);
  m.dy = Median(dy);
  m.scale = Median(sc);
  return m;
}

namespace {
bool KeypointFeatures(const FaceBox& s, std::array<double, KeypointBoxMapping::kFeatures>* f) {
  if (s.keypoints.size() != 6 || !(s.w > 0)) return false;
  (*f)[0] = 1.0;
  for (int k = 0; k < 6; ++k) {
    (*f)[1 + 2 * k] = (s.keypoints[k].x - s.cx) / s.w;
    (*f)[2 + 2 * k] = (s.keypoints[k].y - s.cy) / s.w;
  }
  return true;
}
}  // namespace

FaceBox KeypointBoxMapping::Apply(const FaceBox& s) const {
  std::array<double, kFeatures> f;
  if (!valid || !KeypointFeatures(s, &f)) return fallback.Apply(s);
  double out[3] = {0, 0, 0};
  for (int r = 0; r < 3; ++r)
    for (int i = 0; i < kFeatures; ++i) out[r] += coef[r][i] * f[i];
  FaceBox d = s;
  d.cx = s.cx + out[0] * s.w;
  d.cy = s.cy + out[1] * s.w;
  d.w = d.h = std::max(0.3, out[2]) * s.w;
  return d;
}

KeypointBoxMapping FitKeypointBoxMapping(const std::vector<FaceBox>& source,
                                         const std::vector<FaceBox>& target) {
  KeypointBoxMapping m;
  m.fallback = FitBoxMapping(source, target);
  constexpr int n = KeypointBoxMapping::kFeatures;
  Eigen::Matrix<double, n, n> a = Eigen::Matrix<double, n, n>::Zero();
  Eigen::Matrix<double, n, 3> b = Eigen::Matrix<double, n, 3>::Zero();
  int used = 0;
  for (size_t i = 0; i < source.size() && i < target.size(); ++i) {
    std::array<double, n> f;
    if (!KeypointFeatures(source[i], &f)) continue;
    const Eigen::Map<const Eigen::Matrix<double, n, 1>> x(f.data());
    const Eigen::Vector3d y((target[i].cx - source[i].cx) / source[i].w,
                            (target[i].cy - source[i].cy) / source[i].w, target[i].w / source[i].w);
    a += x * x.transpose();
    b += x * y.transpose();
    ++used;
  }
  if (used < 2 * n) return m;
  a += 1e-3 * Eigen::Matrix<double, n, n>::Identity();
  const Eigen::Matrix<double, n, 3> c = a.ldlt().solve(b);
  for (int r = 0; r < 3; ++r)
    for (int i = 0; i < n; ++i) m.coef[r][i] = c(i, r);
  m.valid = true;
  return m;
}

FaceBox WithLandmarkKeypoints(const FaceBox& box, const Landmarks& l) {
  auto mean = [&](int a, int b) {
    Point2 p;
    for (int i = a; i <= b; ++i) {
      p.x += l[i].x;
      p.y += l[i].y;
    }
    p.x /= (b - a + 1);
    p.y /= (b - a + 1);
    return p;
  };
  FaceBox out = box;
  out.keypoints = {mean(36, 41), mean(42, 47), l[30], mean(48, 67), mean(0, 1), mean(15, 16)};
  return out;
}

std::string DefaultShapePredictorPath() {
  if (const char* env = std::getenv("HEED_SHAPE_PREDICTOR"); env != nullptr && *env != '\0') {
    return env;
  }
  return "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

struct LandmarkModel::Impl {
  dlib::shape_predictor predictor;
};

LandmarkModel::LandmarkModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LandmarkModel::~LandmarkModel() = default;

Result<std::shared_ptr<const LandmarkModel>> LandmarkModel::Load(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    return IoError(path +
                   ": dlib shape predictor not found (Debian package libdlib-data; "
                   "scripts/setup.sh installs it)");
  }
  auto impl = std::make_unique<Impl>();
  try {
    dlib::deserialize(path) >> impl->predictor;
  } catch (const std::exception& e) {
    return IoError(path + ": cannot read the dlib shape predictor: " + e.what());
  }
  if (impl->predictor.num_parts() != kNumLandmarks) {
    return InvalidInput(path + ": expected a 68-point shape predictor, got " +
                        std::to_string(impl->predictor.num_parts()) + " points");
  }
  return std::shared_ptr<const LandmarkModel>(new LandmarkModel(std::move(impl)));
}

Landmarks LandmarkModel::Fit(const cv::Mat& gray, const FaceBox& box) const {
  CV_Assert(gray.type() == CV_8UC1);
  dlib::cv_image<unsigned char> img(gray);
  const dlib::rectangle r(std::lround(box.left()), std::lround(box.top()),
                          std::lround(box.left() + box.w - 1), std::lround(box.top() + box.h - 1));
  const dlib::full_object_detection shape = impl_->predictor(img, r);
  Landmarks out;
  for (int i = 0; i < kNumLandmarks; ++i) {
    out[i] = {static_cast<double>(shape.part(i).x()), static_cast<double>(shape.part(i).y())};
  }
  return out;
}

struct HogFaceDetector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  int upsample = 0;
};

HogFaceDetector::HogFaceDetector(int upsample) : impl_(std::make_unique<Impl>()) {
  impl_->upsample = upsample;
}
HogFaceDetector::~HogFaceDetector() = default;

std::vector<FaceBox> HogFaceDetector::Detect(const cv::Mat& gray) {
  CV_Assert(gray.type() == CV_8UC1);
  dlib::cv_image<unsigned char> img(gray);
  std::vector<std::pair<double, dlib::rectangle>> dets;
  dlib::array2d<unsigned char> up;
  double factor = 1.0;
  if (impl_->upsample > 0) {
    dlib::assign_image(up, img);
    for (int i = 0; i < impl_->upsample; ++i) {
      dlib::pyramid_up(up);
      factor *= 2.0;
    }
    impl_->detector(up, dets, 0.0);
  } else {
    impl_->detector(img, dets, 0.0);
  }
  std::vector<FaceBox> out;
  for (const auto& [score, r] : dets) {
    FaceBox b;
    b.w = (r.width()) / factor;
    b.h = (r.height()) / factor;
    b.cx = (r.left() + r.width() / 2.0) / factor;
    b.cy = (r.top() + r.height() / 2.0) / factor;
    b.score = 1.0 / (1.0 + std::exp(-score));  // SVM margin to (0, 1)
    out.push_back(b);
  }
  return out;
}

}  // namespace heed::headpose
