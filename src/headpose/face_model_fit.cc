#include <algorithm>
#include <cmath>
#include <numbers>

#include "heed/headpose/pose.h"

namespace heed::headpose {

std::string FaceFitOptions::Validate() const {
  if (!(max_abs_yaw_deg > 0 && max_abs_yaw_deg <= 90)) return "max_abs_yaw_deg must be in (0, 90]";
  if (iterations < 1) return "iterations must be >= 1";
  if (!(eye_corner_distance_m > 0)) return "eye_corner_distance_m must be > 0";
  return {};
}

namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;

struct Sample {
  Mat23 r2;  // first two rows of camera_from_head
  std::array<Eigen::Vector2d, kNumLandmarks> u;
  double s = 1.0;
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
};

// Mean yaw error of the IPPE solver with the template (eyes at +-a, jaw angles at +-b, h below).
double IppeYawError(const std::vector<const LabelledLandmarks*>& samples, const FaceModel& base,
                    double a, double b, double h) {
  FaceModel m = base;
  m.ippe_template = {Eigen::Vector2d(-a, 0), Eigen::Vector2d(a, 0), Eigen::Vector2d(-b, h),
                     Eigen::Vector2d(b, h)};
  double sum = 0;
  int n = 0;
  for (const LabelledLandmarks* s : samples) {
    const CameraIntrinsics k =
        CameraIntrinsics::Default(s->image_width, s->image_height, s->focal_factor);
    auto pose = SolvePose(s->landmarks, k, m, PoseSolver::kIppe4);
    sum += pose.ok() ? std::abs(pose->angles.yaw_deg - s->label.yaw_deg) : 90.0;
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

}  // namespace

Result<FaceFitSummary> FitFaceModel(const std::vector<LabelledLandmarks>& samples,
                                    const FaceFitOptions& options, const FaceModel& base) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("face fit: " + e);
  std::vector<Sample> use;
  std::vector<const LabelledLandmarks*> used;
  for (const LabelledLandmarks& s : samples) {
    if (std::abs(s.label.yaw_deg) > options.max_abs_yaw_deg) continue;
    Sample x;
    x.r2 = CameraFromHead(s.label).topRows<2>();
    for (int j = 0; j < kNumLandmarks; ++j) x.u[j] = {s.landmarks[j].x, s.landmarks[j].y};
    use.push_back(x);
    used.push_back(&s);
  }
  if (use.size() < 10) {
    return CannotFit("face fit: need at least 10 labelled faces within +-" +
                     std::to_string(options.max_abs_yaw_deg) + " deg yaw, got " +
                     std::to_string(use.size()));
  }
  // Initial face: the first sample's landmarks, flat.
  std::array<Eigen::Vector3d, kNumLandmarks> x;
  {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& u : use[0].u) mean += u;
    mean /= kNumLandmarks;
    for (int j = 0; j < kNumLandmarks; ++j)
      x[j] = {use[0].u[j].x() - mean.x(), use[0].u[j].y() - mean.y(), 0};
  }
  auto normalise = [&] {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : x) c += p;
    c /= kNumLandmarks;
    for (auto& p : x) p -= c;
    const double eye = (x[45] - x[36]).norm();
    for (auto& p : x) p *= options.eye_corner_distance_m / eye;
  };
  normalise();
  double residual = 0;
  for (int it = 0; it < options.iterations; ++it) {
    // Per sample: scale and translation given the face (least squares, centred).
    for (Sample& s : use) {
      Eigen::Vector2d qm = Eigen::Vector2d::Zero(), um = Eigen::Vector2d::Zero();
      std::array<Eigen::Vector2d, kNumLandmarks> q;
      for (int j = 0; j < kNumLandmarks; ++j) {
        q[j] = s.r2 * x[j];
        qm += q[j];
        um += s.u[j];
      }
      qm /= kNumLandmarks;
      um /= kNumLandmarks;
      double num = 0, den = 0;
      for (int j = 0; j < kNumLandmarks; ++j) {
        num += (q[j] - qm).dot(s.u[j] - um);
        den += (q[j] - qm).squaredNorm();
      }
      s.s = den > 0 ? num / den : 1.0;
      s.t = um - s.s * qm;
    }
    // Per landmark: the 3D point given every sample's scale and translation.
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    for (const Sample& s : use) a += s.s * s.s * s.r2.transpose() * s.r2;
    a += 1e-12 * Eigen::Matrix3d::Identity();
    const Eigen::LDLT<Eigen::Matrix3d> solve(a);
    for (int j = 0; j < kNumLandmarks; ++j) {
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (const Sample& s : use) b += s.s * s.r2.transpose() * (s.u[j] - s.t);
      x[j] = solve.solve(b);
    }
    normalise();
  }
  {
    double sum = 0;
    for (const Sample& s : use) {
      double e = 0;
      for (int j = 0; j < kNumLandmarks; ++j) e += (s.s * s.r2 * x[j] + s.t - s.u[j]).norm();
      // s.s maps metres to pixels; report relative to the model's eye distance in pixels.
      sum += e / kNumLandmarks / std::max(1e-9, s.s * options.eye_corner_distance_m);
    }
    residual = sum / static_cast<double>(use.size());
  }
  FaceFitSummary out;
  out.model = base;
  out.model.points = x;
  out.samples_used = static_cast<int>(use.size());
  out.mean_residual = residual;
  // Weak-perspective least squares with noisy label rotations flattens the face (the depth is
  // estimated from small out-of-plane motions and shrinks, as in errors-in-variables
  // regression), so the depth is rescaled to the factor that gives the full solver the least
  // yaw error on these samples.
  {
    double best_k = 1.0, best_err = 1e300;
    const auto flat = out.model.points;
    for (double k = 0.5; k <= 4.0 + 1e-9; k += 0.1) {
      for (int j = 0; j < kNumLandmarks; ++j)
        out.model.points[j] = {flat[j].x(), flat[j].y(), k * flat[j].z()};
      double err = 0;
      for (const LabelledLandmarks* s : used) {
        const CameraIntrinsics cam =
            CameraIntrinsics::Default(s->image_width, s->image_height, s->focal_factor);
        auto pose = SolvePose(s->landmarks, cam, out.model, PoseSolver::kFull);
        err += pose.ok() ? std::abs(pose->angles.yaw_deg - s->label.yaw_deg) : 90.0;
      }
      if (err < best_err) {
        best_err = err;
        best_k = k;
      }
    }
    for (int j = 0; j < kNumLandmarks; ++j)
      out.model.points[j] = {flat[j].x(), flat[j].y(), best_k * flat[j].z()};
    out.depth_scale = best_k;
  }
  // The planar template: eyes at the fitted eye corners' half distance, jaw angles on a grid.
  const double a = options.eye_corner_distance_m / 2;
  double best_b = std::abs(x[13].x() - x[3].x()) / 2,
         best_h = ((x[3].y() + x[13].y()) / 2) - ((x[36].y() + x[45].y()) / 2);
  double best = IppeYawError(used, out.model, a, best_b, best_h);
  // Coarse grid, then a finer one around the best cell.
  for (double step : {0.1 * a, 0.025 * a}) {
    const double b0 = step > 0.05 * a ? 0.6 * a : best_b - 0.1 * a;
    const double b1 = step > 0.05 * a ? 1.8 * a : best_b + 0.1 * a;
    const double h0 = step > 0.05 * a ? 0.4 * a : best_h - 0.1 * a;
    const double h1 = step > 0.05 * a ? 2.4 * a : best_h + 0.1 * a;
    for (double b = b0; b <= b1 + 1e-12; b += step) {
      for (double h = h0; h <= h1 + 1e-12; h += step) {
        if (b <= 0 || h <= 0) continue;
        const double e = IppeYawError(used, out.model, a, b, h);
        if (e < best) {
          best = e;
          best_b = b;
          best_h = h;
        }
      }
    }
  }
  out.model.ippe_template = {Eigen::Vector2d(-a, 0), Eigen::Vector2d(a, 0),
                             Eigen::Vector2d(-best_b, best_h), Eigen::Vector2d(best_b, best_h)};
  return out;
}

}  // namespace heed::headpose
