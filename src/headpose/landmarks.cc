#include "heed/headpose/landmarks.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

// dlib's shape_predictor, read from its file into flat arrays and evaluated with the same
// arithmetic in the same order (so the landmarks are bit-identical to dlib's, checked by
// landmarks_test.cc), but faster: dlib keeps each of the 120 000 leaf vectors (136 floats) in
// its own heap block and sums them tree by tree as it walks the trees, so a fit waits on about
// 7 500 cache misses into 65 MB of leaves. Here each cascade level first walks its 500 trees
// (cheap, the split features are small) and then sums the chosen leaves, prefetching a few
// trees ahead. The file format is dlib's (shape_predictor.h: version 1, initial shape, forests,
// anchor indices, deltas).
struct LandmarkModel::Impl {
  struct Split {
    uint32_t idx1, idx2;
    float thresh;
  };
  struct Level {
    std::vector<unsigned long> anchor_idx;
    std::vector<dlib::vector<float, 2>> deltas;
    size_t trees = 0;
    int splits_per_tree = 0;
    int leaves_per_tree = 0;
    std::vector<Split> splits;  // trees x splits_per_tree
    std::vector<float> leaves;  // trees x leaves_per_tree x dims
  };
  dlib::matrix<float, 0, 1> initial_shape;
  std::vector<Level> levels;
  long dims = 0;

  void Read(std::istream& in);
  dlib::matrix<float, 0, 1> Run(const dlib::cv_image<unsigned char>& img, const dlib::rectangle& r,
                                int max_levels) const;
};

void LandmarkModel::Impl::Read(std::istream& in) {
  int version = 0;
  dlib::deserialize(version, in);
  if (version != 1) throw dlib::serialization_error("not a version 1 dlib shape_predictor");
  dlib::deserialize(initial_shape, in);
  dims = initial_shape.size();
  if (dims <= 0 || dims % 2 != 0) throw dlib::serialization_error("bad initial shape");
  unsigned long num_levels = 0;
  dlib::deserialize(num_levels, in);
  if (num_levels > 1000) throw dlib::serialization_error("too many cascade levels");
  levels.resize(num_levels);
  for (Level& level : levels) {
    unsigned long trees = 0;
    dlib::deserialize(trees, in);
    if (trees > 100000) throw dlib::serialization_error("too many trees");
    level.trees = trees;
    for (unsigned long t = 0; t < trees; ++t) {
      dlib::impl::regression_tree tree;
      deserialize(tree, in);  // found by ADL (a friend of regression_tree)
      if (t == 0) {
        level.splits_per_tree = static_cast<int>(tree.splits.size());
        level.leaves_per_tree = static_cast<int>(tree.leaf_values.size());
        level.splits.reserve(trees * level.splits_per_tree);
        level.leaves.reserve(trees * level.leaves_per_tree * dims);
      }
      if (static_cast<int>(tree.splits.size()) != level.splits_per_tree ||
          static_cast<int>(tree.leaf_values.size()) != level.leaves_per_tree ||
          level.leaves_per_tree != level.splits_per_tree + 1) {
        throw dlib::serialization_error("trees of unequal depth");
      }
      for (const auto& sp : tree.splits) {
        level.splits.push_back(
            {static_cast<uint32_t>(sp.idx1), static_cast<uint32_t>(sp.idx2), sp.thresh});
      }
      for (const auto& v : tree.leaf_values) {
        if (v.size() != dims) throw dlib::serialization_error("leaf of the wrong size");
        level.leaves.insert(level.leaves.end(), &v(0), &v(0) + dims);
      }
    }
  }
  std::vector<std::vector<unsigned long>> anchors;
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;
  dlib::deserialize(anchors, in);
  dlib::deserialize(deltas, in);
  if (anchors.size() != num_levels || deltas.size() != num_levels) {
    throw dlib::serialization_error("pixel features for a different number of levels");
  }
  for (size_t i = 0; i < num_levels; ++i) {
    Level& level = levels[i];
    if (anchors[i].size() != deltas[i].size()) throw dlib::serialization_error("bad features");
    for (unsigned long a : anchors[i]) {
      if (a >= static_cast<unsigned long>(dims / 2)) throw dlib::serialization_error("bad anchor");
    }
    for (const Split& sp : level.splits) {
      if (sp.idx1 >= deltas[i].size() || sp.idx2 >= deltas[i].size()) {
        throw dlib::serialization_error("split on a missing feature");
      }
    }
    level.anchor_idx = std::move(anchors[i]);
    level.deltas = std::move(deltas[i]);
  }
}

dlib::matrix<float, 0, 1> LandmarkModel::Impl::Run(const dlib::cv_image<unsigned char>& img,
                                                   const dlib::rectangle& r, int max_levels) const {
  dlib::matrix<float, 0, 1> current = initial_shape;
  std::vector<float> features;
  std::vector<uint32_t> leaf;
  const int n = std::min<int>(max_levels, static_cast<int>(levels.size()));
  constexpr size_t kAhead = 6;  // trees prefetched ahead
  for (int l = 0; l < n; ++l) {
    const Level& level = levels[l];
    dlib::impl::extract_feature_pixel_values(img, r, current, initial_shape, level.anchor_idx,
                                             level.deltas, features);
    leaf.resize(level.trees);
    const int ns = level.splits_per_tree;
    const float* f = features.data();
    for (size_t t = 0; t < level.trees; ++t) {
      const Split* sp = &level.splits[t * ns];
      int i = 0;
      while (i < ns) i = f[sp[i].idx1] - f[sp[i].idx2] > sp[i].thresh ? 2 * i + 1 : 2 * i + 2;
      leaf[t] = static_cast<uint32_t>(i - ns);
    }
    float* cur = &current(0);
    const size_t stride = static_cast<size_t>(level.leaves_per_tree) * dims;
    const float* leaves = level.leaves.data();
    for (size_t t = 0; t < level.trees; ++t) {
      if (t + kAhead < level.trees) {
        const char* p =
            reinterpret_cast<const char*>(leaves + (t + kAhead) * stride + leaf[t + kAhead] * dims);
        for (long b = 0; b < dims * static_cast<long>(sizeof(float)); b += 64) {
          __builtin_prefetch(p + b);
        }
      }
      const float* v = leaves + t * stride + leaf[t] * dims;
      for (long d = 0; d < dims; ++d) cur[d] += v[d];
    }
  }
  return current;
}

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
    std::ifstream in(path, std::ios::binary);
    if (!in) return IoError(path + ": cannot open the dlib shape predictor");
    impl->Read(in);
  } catch (const std::exception& e) {
    return IoError(path + ": cannot read the dlib shape predictor: " + e.what());
  }
  if (impl->dims != 2 * kNumLandmarks) {
    return InvalidInput(path + ": expected a 68-point shape predictor, got " +
                        std::to_string(impl->dims / 2) + " points");
  }
  return std::shared_ptr<const LandmarkModel>(new LandmarkModel(std::move(impl)));
}

int LandmarkModel::cascade_levels() const { return static_cast<int>(impl_->levels.size()); }

Landmarks LandmarkModel::Fit(const cv::Mat& gray, const FaceBox& box, int max_levels) const {
  CV_Assert(gray.type() == CV_8UC1);
  dlib::cv_image<unsigned char> img(gray);
  const dlib::rectangle r(std::lround(box.left()), std::lround(box.top()),
                          std::lround(box.left() + box.w - 1), std::lround(box.top() + box.h - 1));
  const dlib::matrix<float, 0, 1> shape =
      impl_->Run(img, r, max_levels < 0 ? cascade_levels() : max_levels);
  // As dlib's full_object_detection: normalised shape to the box, rounded to whole pixels.
  const dlib::point_transform_affine to_image = dlib::impl::unnormalizing_tform(r);
  Landmarks out;
  for (int i = 0; i < kNumLandmarks; ++i) {
    const dlib::point p = to_image(dlib::impl::location(shape, i));
    out[i] = {static_cast<double>(p.x()), static_cast<double>(p.y())};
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
