#include "heed/headpose/pose.h"

#include "heed/io/output_dir.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <sstream>

namespace heed::headpose {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d Rx(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }
Eigen::Matrix3d Ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix(); }
Eigen::Matrix3d Rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }

double EyeDistance(const Landmarks& l) { return std::hypot(l[45].x - l[36].x, l[45].y - l[36].y); }
}  // namespace

const std::vector<int>& FullSolverLandmarks() {
  // All 68: on ../shared/data/aflw2000_dev the jaw contour helps within +-45 deg yaw (4.1 deg
  // cross-validated yaw MAE with, 4.5 without) though it follows the silhouette at profile.
  static const std::vector<int> kLandmarks = [] {
    std::vector<int> v;
    for (int l = 0; l < kNumLandmarks; ++l) v.push_back(l);
    return v;
  }();
  return kLandmarks;
}

namespace internal {
extern const char* const kDefaultFaceModelJson;  // generated from data/headpose/face_model.json
}  // namespace internal

Eigen::Matrix3d CameraFromHead(const HeadAngles& a) {
  return Rx(-a.pitch_deg * kDeg) * Ry(a.yaw_deg * kDeg) * Rz(a.roll_deg * kDeg);
}

HeadAngles AnglesFromCameraFromHead(const Eigen::Matrix3d& r) {
  // r = Rx(a) Ry(b) Rz(c): r02 = sin b, r12 = -sin a cos b, r22 = cos a cos b,
  // r01 = -cos b sin c, r00 = cos b cos c.
  const double b = std::asin(std::clamp(r(0, 2), -1.0, 1.0));
  const double a = std::atan2(-r(1, 2), r(2, 2));
  const double c = std::atan2(-r(0, 1), r(0, 0));
  return {b / kDeg, -a / kDeg, c / kDeg};
}

CameraIntrinsics CameraIntrinsics::Default(int width, int height, double focal_factor) {
  CameraIntrinsics k;
  k.fx = k.fy = focal_factor * std::max(width, height);
  k.cx = width / 2.0;
  k.cy = height / 2.0;
  return k;
}

Result<CameraIntrinsics> LoadIntrinsics(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) return IoError(path + ": no such file");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) {
      return InvalidInput(path + ": not an OpenCV YAML/XML file");
    }
  } catch (const cv::Exception& e) {
    return InvalidInput(path + ": not an OpenCV YAML/XML file: " + e.what());
  }
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  if (k.empty()) fs["K"] >> k;
  if (k.empty() || k.rows != 3 || k.cols != 3) {
    return InvalidInput(path + ": key camera_matrix: expected a 3x3 matrix");
  }
  k.convertTo(k, CV_64F);
  CameraIntrinsics out;
  out.fx = k.at<double>(0, 0);
  out.fy = k.at<double>(1, 1);
  out.cx = k.at<double>(0, 2);
  out.cy = k.at<double>(1, 2);
  if (!(out.fx > 0 && out.fy > 0) || !std::isfinite(out.cx) || !std::isfinite(out.cy)) {
    return InvalidInput(path + ": key camera_matrix: focal lengths must be positive");
  }
  fs["distortion_coefficients"] >> d;
  if (d.empty()) fs["D"] >> d;
  if (!d.empty()) {
    d.convertTo(d, CV_64F);
    const int n = static_cast<int>(d.total());
    if (n != 4 && n != 5) {
      return InvalidInput(path + ": key distortion_coefficients: expected 4 or 5 values");
    }
    for (int i = 0; i < n; ++i) out.distortion[i] = d.at<double>(i);
  }
  return out;
}

Result<PoseSolver> ParsePoseSolver(const std::string& name) {
  if (name == "ippe4") return PoseSolver::kIppe4;
  if (name == "full") return PoseSolver::kFull;
  return InvalidInput("unknown solver '" + name + "' (expected ippe4 or full)");
}

const char* PoseSolverName(PoseSolver solver) {
  return solver == PoseSolver::kIppe4 ? "ippe4" : "full";
}

Result<PoseEstimate> SolvePose(const Landmarks& landmarks, const CameraIntrinsics& camera,
                               const FaceModel& model, PoseSolver solver) {
  for (const Point2& p : landmarks) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return InvalidInput("landmark not finite");
  }
  const double eye = EyeDistance(landmarks);
  if (!(eye > 2.0)) return InvalidInput("degenerate landmarks (eye corners coincide)");
  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(camera.distortion.data()));
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  cv::Mat rvec, tvec;
  if (solver == PoseSolver::kIppe4) {
    for (int i = 0; i < 4; ++i) {
      const int l = kIppeLandmarks[i];
      object.emplace_back(model.ippe_template[i].x(), model.ippe_template[i].y(), 0.0);
      image.emplace_back(landmarks[l].x, landmarks[l].y);
    }
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat errors;
    try {
      const int n = cv::solvePnPGeneric(object, image, k, dist, rvecs, tvecs, false,
                                        cv::SOLVEPNP_IPPE, cv::noArray(), cv::noArray(), errors);
      if (n < 1) return InvalidInput("IPPE found no pose");
    } catch (const cv::Exception& e) {
      return InvalidInput(std::string("IPPE failed: ") + e.what());
    }
    // IPPE returns the two planar solutions sorted by reprojection error; keep the best one
    // whose face plane faces the camera.
    int pick = 0;
    for (int i = 0; i < static_cast<int>(rvecs.size()); ++i) {
      cv::Matx33d r;
      cv::Rodrigues(rvecs[i], r);
      if (r(2, 2) > 0) {  // head z (into the head) points away from the camera
        pick = i;
        break;
      }
    }
    rvec = rvecs[pick];
    tvec = tvecs[pick];
  } else {
    for (int l : FullSolverLandmarks()) {
      object.emplace_back(model.points[l].x(), model.points[l].y(), model.points[l].z());
      image.emplace_back(landmarks[l].x, landmarks[l].y);
    }
    try {
      // A shallow point set has two nearby minima (the face turned one way or the other), so
      // Levenberg-Marquardt starts from EPnP and from frontal and +-30 deg turned heads at EPnP's
      // distance, and the least reprojection error wins.
      cv::Mat r0, t0;
      if (!cv::solvePnP(object, image, k, dist, r0, t0, false, cv::SOLVEPNP_EPNP)) {
        return InvalidInput("EPnP found no pose");
      }
      double best = std::numeric_limits<double>::infinity();
      std::vector<cv::Point2d> proj;
      for (int start = 0; start < 4; ++start) {
        cv::Mat r = r0.clone(), t = t0.clone();
        if (start > 0) {
          const double yaw = (start - 2) * 30.0 * kDeg;
          cv::Mat rm;
          cv::eigen2cv(Eigen::Matrix3d(Ry(yaw)), rm);
          cv::Rodrigues(rm, r);
        }
        cv::solvePnPRefineLM(object, image, k, dist, r, t);
        cv::projectPoints(object, r, t, k, dist, proj);
        double e = 0;
        for (size_t i = 0; i < proj.size(); ++i) {
          e += (proj[i].x - image[i].x) * (proj[i].x - image[i].x) +
               (proj[i].y - image[i].y) * (proj[i].y - image[i].y);
        }
        if (t.at<double>(2) > 0 && e < best) {
          best = e;
          rvec = r;
          tvec = t;
        }
      }
      if (rvec.empty()) return InvalidInput("PnP found no pose in front of the camera");
    } catch (const cv::Exception& e) {
      return InvalidInput(std::string("PnP failed: ") + e.what());
    }
  }
  std::vector<cv::Point2d> reproj;
  cv::projectPoints(object, rvec, tvec, k, dist, reproj);
  double sq = 0;
  for (size_t i = 0; i < reproj.size(); ++i) {
    const double dx = reproj[i].x - image[i].x, dy = reproj[i].y - image[i].y;
    sq += dx * dx + dy * dy;
  }
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  PoseEstimate out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.camera_from_head(i, j) = r(i, j);
  out.head_in_camera_m = {tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  if (!(out.head_in_camera_m.z() > 0)) return InvalidInput("pose behind the camera");
  out.angles = AnglesFromCameraFromHead(out.camera_from_head);
  out.rms_reprojection_px = std::sqrt(sq / static_cast<double>(reproj.size()));
  out.face_size_px = eye;
  return out;
}

// --- Face model I/O ---------------------------------------------------------------------------

namespace {
Result<FaceModel> FaceModelFromJson(const nlohmann::json& j, const std::string& where) {
  FaceModel m;
  try {
    const auto& pts = j.at("points_m");
    if (!pts.is_array() || pts.size() != kNumLandmarks) {
      return InvalidInput(where + ": key points_m: expected 68 points");
    }
    for (int i = 0; i < kNumLandmarks; ++i) {
      m.points[i] = {pts[i].at(0).get<double>(), pts[i].at(1).get<double>(),
                     pts[i].at(2).get<double>()};
    }
    const auto& tpl = j.at("ippe_template_m");
    if (!tpl.is_array() || tpl.size() != 4) {
      return InvalidInput(where + ": key ippe_template_m: expected 4 points");
    }
    for (int i = 0; i < 4; ++i)
      m.ippe_template[i] = {tpl[i].at(0).get<double>(), tpl[i].at(1).get<double>()};
    for (auto [key, mapping] : {std::pair{"blazeface_mapping", &m.blazeface_mapping},
                                std::pair{"crop_mapping", &m.crop_mapping}}) {
      const auto& b = j.at(key);
      mapping->dx = b.at("dx").get<double>();
      mapping->dy = b.at("dy").get<double>();
      mapping->scale = b.at("scale").get<double>();
      if (!(mapping->scale > 0)) return InvalidInput(where + ": key " + key + ".scale must be > 0");
    }
    m.source = j.value("source", "");
    for (auto [key, km] : {std::pair{"blazeface_keypoint_mapping", &m.blazeface_keypoint_mapping},
                           std::pair{"crop_refine_mapping", &m.crop_refine_mapping}}) {
      if (!j.contains(key)) continue;
      const auto& k = j.at(key);
      if (!k.is_array() || k.size() != 3) {
        return InvalidInput(where + ": key " + key + ": expected 3 rows");
      }
      for (int r = 0; r < 3; ++r) {
        if (!k[r].is_array() || k[r].size() != KeypointBoxMapping::kFeatures) {
          return InvalidInput(where + ": key " + key + ": expected 13 columns");
        }
        for (int i = 0; i < KeypointBoxMapping::kFeatures; ++i) {
          km->coef[r][i] = k[r][i].get<double>();
        }
      }
      km->valid = true;
    }
    m.crop_refine_mapping.fallback = BoxMapping{};
    m.blazeface_keypoint_mapping.fallback = m.blazeface_mapping;
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(where + ": " + e.what());
  }
  for (const auto& p : m.points) {
    if (!p.allFinite()) return InvalidInput(where + ": key points_m: value not finite");
  }
  return m;
}
}  // namespace

const FaceModel& DefaultFaceModel() {
  static const FaceModel model = [] {
    auto m = FaceModelFromJson(nlohmann::json::parse(internal::kDefaultFaceModelJson),
                               "built-in face model");
    return m.ok() ? *m : FaceModel{};
  }();
  return model;
}


Result<FaceModel> LoadFaceModel(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError(path + ": cannot open");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(path + ": malformed JSON: " + e.what());
  }
  return FaceModelFromJson(j, path);
}

Status SaveFaceModel(const FaceModel& m, const std::string& path) {
  nlohmann::json j;
  j["source"] = m.source;
  j["frame"] = "head: x toward the image's right, y down, z into the head (frontal view)";
  auto round = [](double v) { return std::round(v * 1e6) / 1e6; };
  for (const auto& p : m.points)
    j["points_m"].push_back({round(p.x()), round(p.y()), round(p.z())});
  for (const auto& p : m.ippe_template)
    j["ippe_template_m"].push_back({round(p.x()), round(p.y())});
  for (auto [key, mapping] : {std::pair{"blazeface_mapping", &m.blazeface_mapping},
                              std::pair{"crop_mapping", &m.crop_mapping}}) {
    j[key] = {
        {"dx", round(mapping->dx)}, {"dy", round(mapping->dy)}, {"scale", round(mapping->scale)}};
  }
  for (auto [key, km] : {std::pair{"blazeface_keypoint_mapping", &m.blazeface_keypoint_mapping},
                         std::pair{"crop_refine_mapping", &m.crop_refine_mapping}}) {
    if (!km->valid) continue;
    for (const auto& row : km->coef) {
      nlohmann::json r = nlohmann::json::array();
      for (double v : row) r.push_back(round(v));
      j[key].push_back(r);
    }
  }
  return io::WriteFileAtomically(path, j.dump(1) + "\n");
}

}  // namespace heed::headpose
