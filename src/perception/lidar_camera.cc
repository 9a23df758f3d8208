#include "heed/perception/lidar_camera.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <numbers>
#include <optional>
#include <string>

namespace heed::perception {

std::string LocaliserOptions::Validate() const {
  if (!(cluster_tolerance_m > 0)) return "cluster_tolerance_m must be > 0";
  if (min_cluster_points < 1) return "min_cluster_points must be >= 1";
  if (!(min_depth_m >= 0) || !(max_range_m > min_depth_m)) return "bad depth range";
  if (!std::isfinite(ground_z_m) || !(ground_margin_m >= 0)) return "bad ground height";
  if (!(box_shrink >= 0 && box_shrink < 0.5)) return "box_shrink must be in [0, 0.5)";
  for (const ClassSize& c : {vehicle, pedestrian, cyclist}) {
    if (!(c.length_m > 0 && c.width_m > 0)) return "class sizes must be positive";
  }
  return {};
}

namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3d>& pts;
  size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(size_t i, size_t d) const { return pts[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B& /*bb*/) const {
    return false;
  }
};

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>,
                                        CloudAdaptor, 3, size_t>;

}  // namespace

std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3d>& points,
                                                double tolerance, int min_points) {
  std::vector<std::vector<int>> clusters;
  if (points.empty()) return clusters;
  CloudAdaptor adaptor{points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<bool> seen(points.size(), false);
  std::vector<std::pair<size_t, double>> hits;
  nanoflann::SearchParams params;
  params.sorted = false;
  const double r2 = tolerance * tolerance;  // L2_Simple works on squared distances
  for (size_t seed = 0; seed < points.size(); ++seed) {
    if (seen[seed]) continue;
    std::vector<int> cluster;
    std::vector<size_t> queue = {seed};
    seen[seed] = true;
    while (!queue.empty()) {
      const size_t i = queue.back();
      queue.pop_back();
      cluster.push_back(static_cast<int>(i));
      hits.clear();
      tree.radiusSearch(points[i].data(), r2, hits, params);
      for (const auto& [j, d] : hits) {
        if (!seen[j]) {
          seen[j] = true;
          queue.push_back(j);
        }
      }
    }
    if (static_cast<int>(cluster.size()) >= min_points) {
      std::sort(cluster.begin(), cluster.end());
      clusters.push_back(std::move(cluster));
    }
  }
  return clusters;
}

LShape FitLShapeAxes(const std::vector<Eigen::Vector2d>& points) {
  LShape out;
  if (points.empty()) return out;
  double best_score = -1.0, best_theta = 0.0;
  std::vector<double> c1(points.size()), c2(points.size());
  for (int step = 0; step < 90; ++step) {
    const double th = step * std::numbers::pi / 180.0;
    const Eigen::Vector2d e1(std::cos(th), std::sin(th)), e2(-std::sin(th), std::cos(th));
    double min1 = 1e300, max1 = -1e300, min2 = 1e300, max2 = -1e300;
    for (size_t i = 0; i < points.size(); ++i) {
      c1[i] = points[i].dot(e1);
      c2[i] = points[i].dot(e2);
      min1 = std::min(min1, c1[i]);
      max1 = std::max(max1, c1[i]);
      min2 = std::min(min2, c2[i]);
      max2 = std::max(max2, c2[i]);
    }
    double score = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const double d1 = std::min(max1 - c1[i], c1[i] - min1);
      const double d2 = std::min(max2 - c2[i], c2[i] - min2);
      score += 1.0 / std::max(std::min(d1, d2), 0.01);
    }
    if (score > best_score) {
      best_score = score;
      best_theta = th;
    }
  }
  out.heading_rad = best_theta;
  const Eigen::Vector2d e1(std::cos(best_theta), std::sin(best_theta)),
      e2(-std::sin(best_theta), std::cos(best_theta));
  out.lo[0] = out.lo[1] = 1e300;
  out.hi[0] = out.hi[1] = -1e300;
  for (const Eigen::Vector2d& p : points) {
    const double c[2] = {p.dot(e1), p.dot(e2)};
    for (int a = 0; a < 2; ++a) {
      out.lo[a] = std::min(out.lo[a], c[a]);
      out.hi[a] = std::max(out.hi[a], c[a]);
    }
  }
  return out;
}

Rectangle CompleteRectangle(const LShape& shape, const Eigen::Vector2d& sensor,
                            const ClassSize& size) {
  const Eigen::Vector2d e1(std::cos(shape.heading_rad), std::sin(shape.heading_rad)),
      e2(-std::sin(shape.heading_rad), std::cos(shape.heading_rad));
  double lo[2] = {shape.lo[0], shape.lo[1]}, hi[2] = {shape.hi[0], shape.hi[1]};
  const double ext[2] = {hi[0] - lo[0], hi[1] - lo[1]};
  const int longer = ext[0] >= ext[1] ? 0 : 1;
  double cost[2];
  for (int len_axis = 0; len_axis < 2; ++len_axis) {
    const double p[2] = {len_axis == 0 ? size.length_m : size.width_m,
                         len_axis == 0 ? size.width_m : size.length_m};
    cost[len_axis] = 10.0 * (std::max(0.0, ext[0] - p[0]) + std::max(0.0, ext[1] - p[1])) +
                     std::abs(ext[longer] - p[longer]);
  }
  const int long_axis = cost[0] <= cost[1] ? 0 : 1;
  const double want[2] = {long_axis == 0 ? size.length_m : size.width_m,
                          long_axis == 0 ? size.width_m : size.length_m};
  const double s[2] = {sensor.dot(e1), sensor.dot(e2)};
  for (int a = 0; a < 2; ++a) {
    if (ext[a] >= want[a]) continue;
    if (s[a] <= lo[a]) {
      hi[a] = lo[a] + want[a];  // the sensor sees the low side; grow away from it
    } else if (s[a] >= hi[a]) {
      lo[a] = hi[a] - want[a];
    } else {
      const double grow = (want[a] - ext[a]) / 2;  // seen face-on: grow both ends
      lo[a] -= grow;
      hi[a] += grow;
    }
  }
  Rectangle r;
  r.heading_rad = shape.heading_rad;
  r.extent1_m = hi[0] - lo[0];
  r.extent2_m = hi[1] - lo[1];
  r.centre = e1 * (lo[0] + hi[0]) / 2 + e2 * (lo[1] + hi[1]) / 2;
  return r;
}

Rectangle FitLShape(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& sensor,
                    const ClassSize& prior) {
  return CompleteRectangle(FitLShapeAxes(points), sensor, prior);
}

namespace {
// Left and right image edges of a rectangle's footprint between heights z0 and z1.
bool ProjectedColumns(const Rectangle& r, double z0, double z1,
                      const Eigen::Matrix4d& lidar_from_vehicle, const CameraModel& cam,
                      double* left, double* right) {
  const Eigen::Vector2d e1(std::cos(r.heading_rad), std::sin(r.heading_rad)),
      e2(-std::sin(r.heading_rad), std::cos(r.heading_rad));
  *left = 1e300;
  *right = -1e300;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d c = r.centre + e1 * ((i & 1) ? 0.5 : -0.5) * r.extent1_m +
                              e2 * ((i & 2) ? 0.5 : -0.5) * r.extent2_m;
    for (double z : {z0, z1}) {
      const Eigen::Vector4d p = lidar_from_vehicle * Eigen::Vector4d(c.x(), c.y(), z, 1.0);
      const Eigen::Vector3d q = cam.image_from_lidar * p;
      if (!(q.z() > 0.1)) return false;
      *left = std::min(*left, q.x() / q.z());
      *right = std::max(*right, q.x() / q.z());
    }
  }
  return true;
}

// One box's points, as sorted indices into the kept (vehicle-frame) points.
struct BoxObject {
  std::vector<int> full;                   // in the whole box
  std::vector<int> inside;                 // in the shrunk gate
  std::vector<std::vector<int>> clusters;  // of `inside`
  std::vector<double> scores;              // how well each cluster explains the box
  std::optional<std::vector<std::vector<int>>> full_clusters;  // of `full`, when first needed
  std::optional<Eigen::Vector2d> contact;  // the ground under the box's bottom edge
  int pick = -1;                           // into clusters
  std::vector<int> object;                 // the chosen cluster grown over the whole box
  std::string failure;
};

size_t CountCommon(const std::vector<int>& a, const std::vector<int>& b) {
  size_t n = 0;
  for (size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i] < b[j]) {
      ++i;
    } else if (b[j] < a[i]) {
      ++j;
    } else {
      ++n, ++i, ++j;
    }
  }
  return n;
}

bool Holds(const std::vector<int>& sorted, int k) {
  return std::binary_search(sorted.begin(), sorted.end(), k);
}

std::vector<Eigen::Vector3d> Gather(const std::vector<Eigen::Vector3d>& points,
                                    const std::vector<int>& at) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(at.size());
  for (int k : at) out.push_back(points[static_cast<size_t>(k)]);
  return out;
}

// Clusters of `at` (indices into `points`), as sorted indices into `points`.
std::vector<std::vector<int>> ClustersOf(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<int>& at,
                                         const LocaliserOptions& options) {
  auto clusters = EuclideanClusters(Gather(points, at), options.cluster_tolerance_m,
                                    options.min_cluster_points);
  for (auto& cl : clusters) {
    for (int& j : cl) j = at[static_cast<size_t>(j)];  // `at` is sorted, so cl stays sorted
  }
  return clusters;
}

// The points in the whole box and in its shrunk gate, in one pass.
void GateBox(const Box2D& b, const std::vector<Eigen::Vector3d>& pix,
             const LocaliserOptions& options, BoxObject* w) {
  const double sx = options.box_shrink * (b.x2 - b.x1), sy = options.box_shrink * (b.y2 - b.y1);
  for (size_t k = 0; k < pix.size(); ++k) {
    const Eigen::Vector3d& q = pix[k];
    if (q.z() < options.min_depth_m) continue;
    if (q.x() >= b.x1 && q.x() <= b.x2 && q.y() >= b.y1 && q.y() <= b.y2) {
      w->full.push_back(static_cast<int>(k));
      if (q.x() >= b.x1 + sx && q.x() <= b.x2 - sx && q.y() >= b.y1 + sy && q.y() <= b.y2 - sy) {
        w->inside.push_back(static_cast<int>(k));
      }
    }
  }
}

// Where the box's bottom centre meets the ground (bird's eye, vehicle frame).
std::optional<Eigen::Vector2d> GroundContact(const Box2D& b, const CameraModel& cam,
                                             const Eigen::Matrix3d& ray_from_pixel,
                                             const Eigen::Matrix4d& vehicle_from_lidar,
                                             double ground_z_m) {
  const Eigen::Vector3d off = cam.image_from_lidar.col(3);
  const Eigen::Vector3d px((b.x1 + b.x2) / 2, b.y2, 1.0);
  // Lidar points on the pixel's ray: X(l) = l * ai * px - ai * off.
  const Eigen::Vector3d d = ray_from_pixel * px, o0 = -ray_from_pixel * off;
  const Eigen::Vector4d dv = vehicle_from_lidar * Eigen::Vector4d(d.x(), d.y(), d.z(), 0.0);
  const Eigen::Vector4d ov = vehicle_from_lidar * o0.homogeneous();
  if (std::abs(dv.z()) <= 1e-12) return std::nullopt;
  const double l = (ground_z_m - ov.z()) / dv.z();
  if (l <= 0) return std::nullopt;
  return Eigen::Vector2d(ov.x() + l * dv.x(), ov.y() + l * dv.y());
}

// How well each cluster explains the box: overlap of its image extent with the box, times the
// square root of its size, times the ground-contact plausibility.
void ScoreClusters(const Box2D& b, const std::vector<Eigen::Vector3d>& pix,
                   const std::vector<Eigen::Vector3d>& vehicle,
                   const std::optional<Eigen::Vector2d>& contact, BoxObject* w) {
  const double box_area = (b.x2 - b.x1) * (b.y2 - b.y1);
  w->scores.clear();
  for (const auto& cl : w->clusters) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (int k : cl) {
      const Eigen::Vector3d& q = pix[static_cast<size_t>(k)];
      x0 = std::min(x0, q.x());
      y0 = std::min(y0, q.y());
      x1 = std::max(x1, q.x());
      y1 = std::max(y1, q.y());
    }
    const double ix = std::max(0.0, std::min(x1, b.x2) - std::max(x0, b.x1));
    const double iy = std::max(0.0, std::min(y1, b.y2) - std::max(y0, b.y1));
    const double inter = ix * iy;
    const double uni = box_area + (x1 - x0) * (y1 - y0) - inter;
    double score = (uni > 0 ? inter / uni : 0.0) * std::sqrt(static_cast<double>(cl.size()));
    if (contact) {
      double dmin = 1e300;
      for (int k : cl) {
        dmin = std::min(dmin, (vehicle[static_cast<size_t>(k)].head<2>() - *contact).norm());
      }
      const double sd = std::max(1.0, 0.15 * contact->norm());
      score *= std::exp(-0.5 * dmin * dmin / (sd * sd)) + 1e-6;
    }
    w->scores.push_back(score);
  }
}

// Picks the best-scoring cluster not excluded and grows it: the shrunk gate keeps background out
// but cuts the object's far ends, so the object is the cluster of the whole box's points that
// holds most of the chosen one. Returns false, changing nothing, if every cluster is excluded.
bool PickCluster(const std::vector<Eigen::Vector3d>& vehicle, const LocaliserOptions& options,
                 const std::vector<char>& excluded, BoxObject* w) {
  int pick = -1;
  for (size_t c = 0; c < w->clusters.size(); ++c) {
    if (!excluded.empty() && excluded[c]) continue;
    if (pick < 0 || w->scores[c] > w->scores[static_cast<size_t>(pick)]) pick = static_cast<int>(c);
  }
  if (pick < 0) return false;
  w->pick = pick;
  const std::vector<int>& chosen = w->clusters[static_cast<size_t>(pick)];
  w->object = chosen;
  if (!options.grow_to_full_box || options.box_shrink <= 0) return true;
  if (!w->full_clusters) w->full_clusters = ClustersOf(vehicle, w->full, options);
  size_t best_overlap = 0;
  const std::vector<int>* grown = nullptr;
  for (const auto& cl : *w->full_clusters) {
    const size_t overlap = CountCommon(cl, chosen);
    if (overlap > best_overlap) {
      best_overlap = overlap;
      grown = &cl;
    }
  }
  if (grown != nullptr && best_overlap * 2 >= chosen.size()) w->object = *grown;
  return true;
}

// Boxes whose objects share points. Each object's points outside the other box are its own. A
// box whose object has (almost) none sees the other's object, in front of its own: it takes its
// best cluster that the other object does not hold and that lies farther than that object's
// nearest point. If there is none, it fails as hidden when its bottom edge meets the ground well
// behind the object it sees; else (two boxes on one object) it keeps what it saw. (Two objects that
// both have points of their own keep theirs: splitting the shared points by the nearer own points
// was tried and changed nothing on KITTI.)
void ResolveOverlaps(const std::vector<Eigen::Vector3d>& vehicle, const LocaliserOptions& options,
                     std::vector<BoxObject>* work) {
  auto owns = [&](const BoxObject& a, const BoxObject& b) {
    size_t own = 0;
    for (int k : a.object) own += Holds(b.full, k) ? 0 : 1;
    return own >=
           std::max<size_t>(static_cast<size_t>(options.min_cluster_points), a.object.size() / 5);
  };
  for (size_t i = 0; i < work->size(); ++i) {
    for (size_t j = i + 1; j < work->size(); ++j) {
      BoxObject& a = (*work)[i];
      BoxObject& b = (*work)[j];
      if (a.pick < 0 || b.pick < 0 || CountCommon(a.object, b.object) == 0) continue;
      const bool a_own = owns(a, b), b_own = owns(b, a);
      if (a_own != b_own) {
        BoxObject& seer = a_own ? b : a;
        const BoxObject& seen = a_own ? a : b;
        // Its own object is hidden behind the one it sees: farther than that one's nearest point.
        double seen_near = std::numeric_limits<double>::infinity();
        for (int k : seen.object) {
          seen_near = std::min(seen_near, vehicle[static_cast<size_t>(k)].head<2>().norm());
        }
        std::vector<char> excluded(seer.clusters.size(), 0);
        for (size_t c = 0; c < seer.clusters.size(); ++c) {
          const std::vector<int>& cl = seer.clusters[c];
          double range = 0;
          for (int k : cl) range += vehicle[static_cast<size_t>(k)].head<2>().norm();
          range /= static_cast<double>(cl.size());
          excluded[c] = CountCommon(cl, seen.object) * 2 > cl.size() || range <= seen_near;
        }
        if (!PickCluster(vehicle, options, excluded, &seer) && seer.contact) {
          // Nothing of its own. If its bottom edge stands well behind the object it sees, its
          // object is hidden; else the two boxes are on one object and it keeps it.
          const double contact_range = seer.contact->norm();
          if (seen_near < contact_range - std::max(2.0, 0.2 * contact_range)) {
            seer.pick = -1;
            seer.object.clear();
            seer.failure = "hidden behind the object of another box";
          }
        }
      }
    }
  }
}
}  // namespace

Result<std::vector<LocalisedObject>> LocaliseBoxes(const std::vector<Eigen::Vector3d>& cloud,
                                                   const Eigen::Matrix4d& vehicle_from_lidar,
                                                   const std::vector<CameraModel>& cameras,
                                                   const std::vector<Box2D>& boxes,
                                                   const LocaliserOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return InvalidInput("localiser: " + e);
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box2D& b = boxes[i];
    if (b.camera < 0 || b.camera >= static_cast<int>(cameras.size())) {
      return InvalidInput("box " + std::to_string(i) + ": camera index " +
                          std::to_string(b.camera) + " out of range");
    }
    if (!(std::isfinite(b.x1) && std::isfinite(b.x2) && std::isfinite(b.y1) &&
          std::isfinite(b.y2)) ||
        !(b.x2 > b.x1 && b.y2 > b.y1)) {
      return InvalidInput("box " + std::to_string(i) +
                          ": corners must be finite with x2 > x1 and y2 > y1");
    }
  }
  // Points in the vehicle frame, off the ground and within range.
  std::vector<int> keep;
  std::vector<Eigen::Vector3d> vehicle;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud[i].allFinite()) continue;
    const Eigen::Vector3d v = (vehicle_from_lidar * cloud[i].homogeneous()).head<3>();
    if (v.z() < options.ground_z_m + options.ground_margin_m) continue;
    if (v.head<2>().norm() > options.max_range_m) continue;
    keep.push_back(static_cast<int>(i));
    vehicle.push_back(v);
  }
  const Eigen::Vector2d sensor = vehicle_from_lidar.block<2, 1>(0, 3);
  const Eigen::Matrix4d lidar_from_vehicle = vehicle_from_lidar.inverse();
  // Pixels and depths, for the cameras that have boxes; per camera the inverse of its
  // projection's left 3x3 (pixel rays for the ground-contact cue).
  std::vector<std::vector<Eigen::Vector3d>> pix(cameras.size());
  std::vector<Eigen::Matrix3d> ray_from_pixel(cameras.size());
  std::vector<bool> used(cameras.size(), false);
  for (const Box2D& b : boxes) used[static_cast<size_t>(b.camera)] = true;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!used[c]) continue;
    ray_from_pixel[c] = cameras[c].image_from_lidar.leftCols<3>().inverse();
    pix[c].resize(keep.size());
    for (size_t k = 0; k < keep.size(); ++k) {
      const Eigen::Vector4d p = cloud[keep[k]].homogeneous();
      const double depth = (cameras[c].camera_from_lidar * p)(2);
      const Eigen::Vector3d q = cameras[c].image_from_lidar * p;
      pix[c][k] = {q.x() / q.z(), q.y() / q.z(), q.z() > 0 ? depth : -1.0};
    }
  }
  // Phase 1, per box: gate the points, cluster, pick the cluster that best explains the box and
  // grow it over the whole box.
  std::vector<BoxObject> work(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box2D& b = boxes[i];
    BoxObject& w = work[i];
    const std::vector<Eigen::Vector3d>& bpix = pix[static_cast<size_t>(b.camera)];
    GateBox(b, bpix, options, &w);
    if (w.inside.empty()) {
      w.failure = "no lidar points in the box";
      continue;
    }
    w.clusters = ClustersOf(vehicle, w.inside, options);
    if (w.clusters.empty()) {
      w.failure = "no cluster of enough points in the box";
      continue;
    }
    std::optional<Eigen::Vector2d> contact;
    if (options.ground_contact_cue) {
      contact = GroundContact(b, cameras[static_cast<size_t>(b.camera)],
                              ray_from_pixel[static_cast<size_t>(b.camera)], vehicle_from_lidar,
                              options.ground_z_m);
    }
    ScoreClusters(b, bpix, vehicle, contact, &w);
    w.contact = contact;
    PickCluster(vehicle, options, {}, &w);
  }
  // Phase 2: a box that sees the object in front of its own takes its own.
  if (options.resolve_overlaps) ResolveOverlaps(vehicle, options, &work);

  std::vector<LocalisedObject> out(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box2D& b = boxes[i];
    const BoxObject& w = work[i];
    LocalisedObject& o = out[i];
    o.cls = b.cls;
    if (w.pick < 0 || w.object.empty()) {
      o.failure = w.failure.empty() ? "no cluster of enough points in the box" : w.failure;
      continue;
    }
    std::vector<Eigen::Vector2d> bev;
    bev.reserve(w.object.size());
    double top = options.ground_z_m;
    for (int k : w.object) {
      bev.push_back(vehicle[static_cast<size_t>(k)].head<2>());
      top = std::max(top, vehicle[static_cast<size_t>(k)].z());
    }
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int k : w.clusters[static_cast<size_t>(w.pick)])
      mean += vehicle[static_cast<size_t>(k)].head<2>();
    mean /= static_cast<double>(w.clusters[static_cast<size_t>(w.pick)].size());
    ClassSize prior = b.cls == ObjectClass::kPedestrian ? options.pedestrian
                      : b.cls == ObjectClass::kCyclist  ? options.cyclist
                                                        : options.vehicle;
    if (b.length_m > 0 && b.width_m > 0) prior = {b.length_m, b.width_m};
    const LShape shape = FitLShapeAxes(bev);
    Rectangle r = CompleteRectangle(shape, sensor, prior);
    const CameraModel& cam = cameras[static_cast<size_t>(b.camera)];
    // Edges at the image border are cut by it and say nothing about the size.
    const bool left_free = b.x1 > 2, right_free = cam.width <= 0 || b.x2 < cam.width - 3;
    if (options.size_from_box && (left_free || right_free)) {
      double best_cost = std::numeric_limits<double>::infinity();
      for (double fl = 0.7; fl <= 1.5 + 1e-9; fl += 0.025) {
        for (double fw = 0.8; fw <= 1.3 + 1e-9; fw += 0.05) {
          const Rectangle c =
              CompleteRectangle(shape, sensor, {fl * prior.length_m, fw * prior.width_m});
          double l = 0, rr = 0;
          if (!ProjectedColumns(c, options.ground_z_m, top, lidar_from_vehicle, cam, &l, &rr))
            continue;
          const double cost = (left_free ? std::abs(l - b.x1) : 0.0) +
                              (right_free ? std::abs(rr - b.x2) : 0.0) +
                              options.size_prior_px * (std::abs(fl - 1.0) + std::abs(fw - 1.0));
          if (cost < best_cost) {
            best_cost = cost;
            r = c;
          }
        }
      }
    }
    o.ok = true;
    o.centre_m = r.centre;
    o.points_mean_m = mean;
    o.heading_rad = r.heading_rad;
    o.points = static_cast<int>(bev.size());
  }
  return out;
}

}  // namespace heed::perception
