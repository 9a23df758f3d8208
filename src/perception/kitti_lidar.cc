#include "heed/perception/kitti_lidar.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

namespace heed::perception {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

std::vector<Eigen::Vector3d> SynthesiseScan(const std::vector<KittiObject>& objects,
                                            const KittiCalib& calib, double ground_y_m,
                                            const ScanOptions& o, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, o.range_noise_sd_m);
  const Eigen::Matrix4d rect_from_velo = calib.RectFromVelo();
  const Eigen::Matrix4d velo_from_rect = rect_from_velo.inverse();
  const Eigen::Vector3d origin = rect_from_velo.block<3, 1>(0, 3);
  const Eigen::Matrix3d rot = rect_from_velo.block<3, 3>(0, 0);
  struct Box {
    Eigen::Matrix3d R;  // rect from box
    Eigen::Vector3d c;
    Eigen::Vector3d half;
  };
  std::vector<Box> boxes;
  for (const KittiObject& ob : objects) {
    Box b;
    b.R = Eigen::AngleAxisd(ob.ry, Eigen::Vector3d::UnitY()).matrix();
    b.c = {ob.X, ob.Y - ob.h / 2, ob.Z};
    b.half = {ob.l / 2, ob.h / 2, ob.w / 2};
    boxes.push_back(b);
  }
  std::vector<Eigen::Vector3d> points;
  const int naz = static_cast<int>(2 * o.azimuth_half_fov_deg / o.azimuth_step_deg);
  for (int e = 0; e < o.beams; ++e) {
    const double el =
        (o.elevation_min_deg + (o.elevation_max_deg - o.elevation_min_deg) * e / (o.beams - 1)) *
        kDeg;
    for (int a = 0; a <= naz; ++a) {
      const double az = (-o.azimuth_half_fov_deg + a * o.azimuth_step_deg) * kDeg;
      const Eigen::Vector3d dv(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                               std::sin(el));
      const Eigen::Vector3d d = rot * dv;
      double best = o.max_range_m;
      if (d.y() > 1e-9) best = std::min(best, (ground_y_m - origin.y()) / d.y());
      for (const Box& b : boxes) {
        const Eigen::Vector3d p = b.R.transpose() * (origin - b.c);
        const Eigen::Vector3d q = b.R.transpose() * d;
        double t0 = 0, t1 = best;
        bool hit = true;
        for (int k = 0; k < 3 && hit; ++k) {
          if (std::abs(q[k]) < 1e-12) {
            if (std::abs(p[k]) > b.half[k]) hit = false;
            continue;
          }
          double ta = (-b.half[k] - p[k]) / q[k], tb = (b.half[k] - p[k]) / q[k];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          if (t0 > t1) hit = false;
        }
        if (hit && t0 > 0 && t0 < best) best = t0;
      }
      if (best >= o.max_range_m) continue;
      const double r = best + noise(rng);
      const Eigen::Vector3d hit_rect = origin + r * d;
      points.push_back((velo_from_rect * hit_rect.homogeneous()).head<3>());
    }
  }
  return points;
}

Result<KittiFrameLocalisation> LocaliseKittiFrame(const std::vector<KittiObject>& objects,
                                                  const KittiCalib& calib, const ScanOptions& scan,
                                                  const LocaliserOptions& localiser,
                                                  uint64_t seed) {
  std::vector<double> ys;
  for (const KittiObject& o : objects) ys.push_back(o.Y);
  std::nth_element(ys.begin(), ys.begin() + static_cast<long>(ys.size() / 2), ys.end());
  const double ground_y = ys.empty() ? 1.65 : ys[ys.size() / 2];
  const auto cloud = SynthesiseScan(objects, calib, ground_y, scan, seed);
  std::vector<Box2D> boxes;
  for (const KittiObject& o : objects) {
    Box2D b;
    b.x1 = o.x1;
    b.y1 = o.y1;
    b.x2 = o.x2;
    b.y2 = o.y2;
    b.cls = io::KittiObjectClass(o.type);
    // KITTI's finer vehicle types, as a detector with truck / bus classes would give.
    if (const auto size = FinerVehicleSize(o.type)) {
      b.length_m = size->length_m;
      b.width_m = size->width_m;
    }
    boxes.push_back(b);
  }
  LocaliserOptions lo = localiser;
  lo.ground_z_m = -ground_y;
  KittiFrameLocalisation out;
  const auto t0 = std::chrono::steady_clock::now();
  auto res = LocaliseBoxes(cloud, calib.VehicleFromVelo(), {calib.Camera2()}, boxes, lo);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!res.ok()) return res.status();
  out.objects = std::move(*res);
  return out;
}

std::string LocalisationEvalOptions::Validate() const {
  if (frame_step < 1) return "frame_step must be >= 1";
  if (!(max_range_m > 0) || !(pass_m > 0)) return "ranges must be positive";
  return localiser.Validate();
}

namespace {
// The score of the records for which `in(record)` holds.
template <typename Pred>
LocalisationScore Score(const std::vector<LocalisedRecord>& records, double pass, Pred&& in) {
  LocalisationScore s;
  std::vector<double> errors;
  double points_error = 0;
  for (const LocalisedRecord& r : records) {
    if (!in(r)) continue;
    ++s.objects;
    if (!r.localised) continue;
    ++s.localised;
    errors.push_back(r.error_m);
    points_error += r.points_mean_error_m;
    s.within += r.error_m <= pass ? 1 : 0;
  }
  s.fraction_within = s.objects > 0 ? static_cast<double>(s.within) / s.objects : 0.0;
  if (!errors.empty()) {
    std::sort(errors.begin(), errors.end());
    s.median_error_m = errors[errors.size() / 2];
    s.p95_error_m = errors[std::min(errors.size() - 1, static_cast<size_t>(0.95 * errors.size()))];
    s.mean_points_error_m = points_error / static_cast<double>(errors.size());
  }
  return s;
}
}  // namespace

Result<LocalisationEval> EvalKittiLocalisation(const std::string& kitti_dir,
                                               const std::vector<std::string>& sequences,
                                               const LocalisationEvalOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("localisation: " + e);
  if (sequences.empty()) return InvalidInput("localisation: no sequences");
  LocalisationEval out;
  double seconds = 0;
  for (const std::string& seq : sequences) {
    auto calib = ReadKittiCalib(kitti_dir + "/calib/" + seq + ".txt");
    if (!calib.ok()) return calib.status();
    auto labels = ReadKittiLabels(kitti_dir + "/label_02/" + seq + ".txt");
    if (!labels.ok()) return labels.status();
    for (size_t i = 0; i < labels->size();) {
      const int frame = (*labels)[i].frame;
      size_t j = i;
      while (j < labels->size() && (*labels)[j].frame == frame) ++j;
      if (frame % options.frame_step != 0) {
        i = j;
        continue;
      }
      std::vector<KittiObject> objects((*labels).begin() + static_cast<long>(i),
                                       (*labels).begin() + static_cast<long>(j));
      i = j;
      auto res = LocaliseKittiFrame(objects, *calib, options.scan, options.localiser,
                                    FrameSeed(options.seed, frame));
      if (!res.ok()) return res.status().WithContext(fmt::format("{} frame {}", seq, frame));
      seconds += res->seconds;
      ++out.frames;
      for (size_t k = 0; k < objects.size(); ++k) {
        const KittiObject& o = objects[k];
        const Eigen::Vector2d truth(o.Z, -o.X);
        if (o.occluded != 0 || o.truncated > 0.0 || truth.norm() > options.max_range_m) continue;
        const LocalisedObject& lo_k = res->objects[k];
        LocalisedRecord rec{.sequence = seq,
                            .frame = frame,
                            .track = o.track,
                            .type = o.type,
                            .range_m = truth.norm(),
                            .length_m = o.l,
                            .width_m = o.w,
                            .height_m = o.h,
                            .ry_rad = o.ry,
                            .localised = lo_k.ok};
        if (lo_k.ok) {
          rec.error_m = (lo_k.centre_m - truth).norm();
          rec.error_x_m = lo_k.centre_m.x() - truth.x();
          rec.error_y_m = lo_k.centre_m.y() - truth.y();
          rec.points = lo_k.points;
          rec.points_mean_error_m = (lo_k.points_mean_m - truth).norm();
        }
        out.records.push_back(std::move(rec));
      }
    }
  }
  const double pass = options.pass_m;
  out.overall = Score(out.records, pass, [](const LocalisedRecord&) { return true; });
  for (const LocalisedRecord& r : out.records) {
    const std::string cls = ObjectClassName(io::KittiObjectClass(r.type));
    if (!out.per_class.contains(cls)) {
      out.per_class[cls] = Score(out.records, pass, [&](const LocalisedRecord& x) {
        return ObjectClassName(io::KittiObjectClass(x.type)) == cls;
      });
    }
    if (!out.per_sequence.contains(r.sequence)) {
      out.per_sequence[r.sequence] = Score(
          out.records, pass, [&](const LocalisedRecord& x) { return x.sequence == r.sequence; });
    }
  }
  out.seconds_per_frame = out.frames > 0 ? seconds / out.frames : 0.0;
  return out;
}

}  // namespace heed::perception
