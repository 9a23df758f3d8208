#include "heed/tracking/kitti.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include "heed/io/kitti.h"
#include "heed/tracking/gmphd.h"
#include "heed/tracking/metrics.h"

namespace heed::tracking {
namespace fs = std::filesystem;
namespace {

struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

Result<std::vector<Pose>> ReadPoses(const std::string& path) {
  auto m = io::ReadKittiPoses(path);
  if (!m.ok()) return m.status();
  std::vector<Pose> poses;
  poses.reserve(m->size());
  for (const auto& rt : *m) poses.push_back({rt.leftCols<3>(), rt.col(3)});
  return poses;
}

// Camera-k point to the world plane (frame-0 camera: forward Z, left -X).
Vec2 ToWorld(const Pose& p, double X, double Y, double Z) {
  const Eigen::Vector3d w = p.R * Eigen::Vector3d(X, Y, Z) + p.t;
  return {w.z(), -w.x()};
}
// Vehicle-frame (x forward, y left) point at frame k to the world plane.
Vec2 VehicleToWorld(const Pose& p, double x, double y) { return ToWorld(p, -y, 0.0, x); }
Vec2 WorldToVehicle(const Pose& p, const Vec2& w) {
  // Invert on the camera's ground plane: camera point c with c = R^T (w3 - t), w3 = (-w.y, ?, w.x);
  // the height is irrelevant for the plane, so use the pose's own height.
  const Eigen::Vector3d w3(-w.y(), p.t.y(), w.x());
  const Eigen::Vector3d c = p.R.transpose() * (w3 - p.t);
  return {c.z(), -c.x()};
}

GmPhdOptions ClassOptions(double clutter_per_m2, double measurement_sd_m) {
  GmPhdOptions o;
  o.p_survival = 0.99;
  o.update.p_detect = 0.9;
  o.update.R = Mat2::Identity() * measurement_sd_m * measurement_sd_m;
  o.update.clutter_intensity = clutter_per_m2;
  o.update.gate_sigma = 6.0;
  o.reduce.prune_threshold = 1e-4;
  o.reduce.merge_threshold = 4.0;
  o.reduce.max_components = 300;
  return o;
}

}  // namespace

std::string KittiOptions::Validate() const {
  if (!(x_max_m > 0 && y_max_m > 0)) return "the region must be positive";
  if (!(p_keep > 0 && p_keep < 1)) return "p_keep must be in (0, 1)";
  if (!(ospa_c_m > 0 && ospa_p >= 1)) return "ospa cut-off > 0, order >= 1";
  if (!(measurement_sd_m > 0)) return "measurement_sd_m must be > 0";
  return {};
}

Result<KittiSummary> EvalKittiSequence(const std::string& kitti_dir, const std::string& seq,
                                       const KittiOptions& o) {
  if (auto e = o.Validate(); !e.empty()) return InvalidInput("kitti: " + e);
  const fs::path root(kitti_dir);
  auto labels = io::ReadKittiLabels((root / "label_02" / (seq + ".txt")).string());
  if (!labels) return labels.status();
  auto poses = ReadPoses((root / "poses" / (seq + ".txt")).string());
  if (!poses) return poses.status();
  int n_frames = static_cast<int>(poses->size());
  for (const io::KittiObject& r : *labels) n_frames = std::max(n_frames, r.frame + 1);
  if (static_cast<int>(poses->size()) < n_frames) {
    return InvalidInput(fmt::format("{}: {} poses for {} frames",
                                    (root / "poses" / (seq + ".txt")).string(), poses->size(),
                                    n_frames));
  }
  // Each frame's labels (all of them: a detector hook sees the whole scene) and their classes,
  // 0 vehicle, 1 pedestrian, 2 cyclist.
  std::vector<std::vector<io::KittiObject>> by_frame(static_cast<size_t>(n_frames));
  std::vector<std::vector<int>> classes(static_cast<size_t>(n_frames));
  for (io::KittiObject& r : *labels) {
    classes[static_cast<size_t>(r.frame)].push_back(static_cast<int>(io::KittiObjectClass(r.type)));
    by_frame[static_cast<size_t>(r.frame)].push_back(std::move(r));
  }
  const double area = o.x_max_m * 2 * o.y_max_m;
  const double class_share[3] = {0.7, 0.2, 0.1};
  const double sigma_a[3] = {2.0, 1.0, 2.0}, vel_sd[3] = {8.0, 1.5, 5.0};
  std::vector<GmPhdFilter> filters;
  for (int c = 0; c < 3; ++c) {
    filters.emplace_back(ClassOptions(o.clutter_mean * class_share[c] / area, o.measurement_sd_m),
                         std::make_shared<ConstantVelocity>(sigma_a[c]),
                         std::make_shared<AdaptiveBirth>(0.03, 0.3, vel_sd[c]));
  }
  std::mt19937_64 rng(o.seed * 1000003ULL + std::hash<std::string>{}(seq));
  std::normal_distribution<double> noise(0.0, o.noise_sd_m);
  std::uniform_real_distribution<double> u01(0, 1), ux(0, o.x_max_m), uy(-o.y_max_m, o.y_max_m);
  std::poisson_distribution<int> clutter(o.clutter_mean);
  KittiSummary s;
  s.sequence = seq;
  std::vector<IdSwitchCounter> switches(4, IdSwitchCounter(o.id_gate_m));
  std::vector<TrackingScore> score(4);  // 3 classes + overall
  double filter_s = 0;
  auto in_region = [&](const Vec2& v) {
    return v.x() > 0 && v.x() <= o.x_max_m && std::abs(v.y()) <= o.y_max_m;
  };
  for (int k = 0; k < n_frames; ++k) {
    const Pose& pose = (*poses)[static_cast<size_t>(k)];
    std::vector<Eigen::Vector2d> truth[4];
    std::vector<int64_t> truth_ids[4];
    std::vector<Vec2> z[3];
    const std::vector<io::KittiObject>& objects = by_frame[static_cast<size_t>(k)];
    std::vector<bool> kept(objects.size(), false);
    bool any_kept = false;
    for (size_t i = 0; i < objects.size(); ++i) {
      const io::KittiObject& r = objects[i];
      const int cls = classes[static_cast<size_t>(k)][i];
      const Vec2 v(r.Z, -r.X);
      if (!in_region(v)) continue;
      const Vec2 w = ToWorld(pose, r.X, r.Y, r.Z);
      truth[cls].push_back(w);
      truth_ids[cls].push_back(r.track);
      truth[3].push_back(w);
      truth_ids[3].push_back(r.track * 4 + cls);
      if (u01(rng) < o.p_keep) {
        if (o.detector) {
          kept[i] = any_kept = true;
        } else {
          z[cls].push_back(VehicleToWorld(pose, v.x() + noise(rng), v.y() + noise(rng)));
        }
      }
    }
    if (o.detector && any_kept) {
      auto found = o.detector(k, objects, kept);
      if (!found.ok()) return found.status().WithContext(fmt::format("{} frame {}", seq, k));
      for (const KittiDetection& d : *found) {
        if (d.cls < 0 || d.cls > 2 || !in_region(Vec2(d.x_m, d.y_m))) continue;
        z[d.cls].push_back(VehicleToWorld(pose, d.x_m, d.y_m));
      }
    }
    for (int c = clutter(rng); c > 0; --c) {
      const double u = u01(rng);
      const int cls = u < class_share[0] ? 0 : u < class_share[0] + class_share[1] ? 1 : 2;
      const double x = ux(rng), y = uy(rng);
      z[cls].push_back(VehicleToWorld(pose, x, y));
    }
    std::vector<Eigen::Vector2d> est[4];
    std::vector<uint64_t> labels[4];
    for (int c = 0; c < 3; ++c) {
      const auto t0 = std::chrono::steady_clock::now();
      const StepSummary st = filters[static_cast<size_t>(c)].Step(z[c], 0.1);
      filter_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      for (const auto& x : st.states) {
        const Vec2 w(x.m(0), x.m(1));
        if (!in_region(WorldToVehicle(pose, w))) continue;
        est[c].push_back(w);
        labels[c].push_back(x.label);
        est[3].push_back(w);
        labels[3].push_back(x.label * 4 + static_cast<uint64_t>(c));
      }
    }
    for (int c = 0; c < 4; ++c) {
      TrackingScore& sc = score[static_cast<size_t>(c)];
      // Frames with neither truth nor estimates of a class say nothing about it.
      if (c < 3 && truth[c].empty() && est[c].empty()) continue;
      sc.mean_ospa_m += Ospa(truth[c], est[c], o.ospa_c_m, o.ospa_p);
      sc.mean_abs_cardinality_error +=
          std::abs(static_cast<double>(est[c].size()) - static_cast<double>(truth[c].size()));
      ++sc.frames;
      sc.truth_objects += truth[c].size();
      switches[static_cast<size_t>(c)].Add(truth_ids[c], truth[c], labels[c], est[c]);
    }
  }
  for (int c = 0; c < 4; ++c) {
    TrackingScore& sc = score[static_cast<size_t>(c)];
    if (sc.frames > 0) {
      sc.mean_ospa_m /= static_cast<double>(sc.frames);
      sc.mean_abs_cardinality_error /= static_cast<double>(sc.frames);
    }
    sc.id_switches = switches[static_cast<size_t>(c)].switches();
    if (c < 3) {
      s.per_class[ObjectClassName(static_cast<ObjectClass>(c))] = sc;
    } else {
      s.overall = sc;
    }
  }
  s.seconds_per_frame = n_frames > 0 ? filter_s / n_frames : 0.0;
  return s;
}

}  // namespace heed::tracking
