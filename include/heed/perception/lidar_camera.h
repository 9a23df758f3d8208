// Lidar-camera object localisation: a 2D detection box in a camera image is moved into the lidar
// point cloud (project the points with the calibration, keep those inside the box and in front
// of the camera, drop the ground), the points are clustered (Euclidean, on a nanoflann KD-tree),
// the cluster that best explains the box is kept, and its centre in the vehicle frame is
// estimated with an L-shape rectangle fit completed to the class's typical size on the sides the
// sensor cannot see.
#pragma once

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/camera.h"
#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::perception {

// The localiser's inputs, defined in core (heed/core/camera.h) so that the readers below
// perception can produce them.
using heed::Box2D;
using heed::CameraModel;
using heed::ClassSize;
using heed::FinerVehicleSize;

struct LocaliserOptions {
  double cluster_tolerance_m = 0.4;  // neighbours closer than this join a cluster
  int min_cluster_points = 4;
  double min_depth_m = 1.0;  // in front of the camera
  double max_range_m = 80.0;
  double ground_z_m = -1.73;     // ground height in the vehicle frame (KITTI: lidar height)
  double ground_margin_m = 0.2;  // points below ground_z_m + margin are ground
  double box_shrink = 0.1;       // keep points in the inner (1 - 2 * shrink) of the box
  // Size the hidden sides so that the completed box projects onto the 2D box's left and right
  // edges (the detector sees the whole silhouette; the lidar only the near faces). Sizes are
  // searched within [0.7, 1.5] x the class length and [0.8, 1.3] x its width.
  bool size_from_box = true;
  // The box's bottom edge touches the ground: clusters far from the ground point seen through
  // its centre are less likely (Gaussian, sd = max(1 m, 15 % of the range)).
  bool ground_contact_cue = true;
  // The shrunk gate keeps background out of the cluster choice but cuts the object's far ends:
  // fit the shape to the cluster of the whole box's points that holds most of the chosen one.
  bool grow_to_full_box = true;
  // A box whose object is (almost) all inside another box, shared with that box's object, sees
  // the object in front of its own: it takes its best cluster farther than that object, or, with
  // none and its bottom edge on the ground well behind that object, fails as hidden.
  bool resolve_overlaps = true;
  double size_prior_px = 8.0;  // pixels of edge mismatch worth a 100 % size deviation
  ClassSize vehicle{4.2, 1.7};
  ClassSize pedestrian{0.84, 0.66};  // KITTI means for pedestrians and cyclists
  ClassSize cyclist{1.76, 0.6};
  std::string Validate() const;
};

struct LocalisedObject {
  bool ok = false;
  std::string failure;  // "no points in the box", "no cluster", ...
  ObjectClass cls = ObjectClass::kVehicle;
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();       // vehicle frame, estimated box centre
  Eigen::Vector2d points_mean_m = Eigen::Vector2d::Zero();  // mean of the cluster's points
  double heading_rad = 0.0;                                 // of the fitted rectangle (mod pi)
  int points = 0;
};

// `cloud` in the lidar frame; `vehicle_from_lidar` maps it to the vehicle frame (x forward,
// y left, z up). One result per box, in order.
Result<std::vector<LocalisedObject>> LocaliseBoxes(const std::vector<Eigen::Vector3d>& cloud,
                                                   const Eigen::Matrix4d& vehicle_from_lidar,
                                                   const std::vector<CameraModel>& cameras,
                                                   const std::vector<Box2D>& boxes,
                                                   const LocaliserOptions& options);

// Euclidean clustering: connected components of points closer than `tolerance`. Clusters with
// fewer than `min_points` are dropped; each cluster lists point indices.
std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3d>& points,
                                                double tolerance, int min_points);

struct Rectangle {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;  // axis 1
  double extent1_m = 0.0;    // along axis 1
  double extent2_m = 0.0;
};

// The observed rectangle of an L-shape fit: heading and the points' extents along both axes.
struct LShape {
  double heading_rad = 0.0;
  double lo[2] = {0, 0};
  double hi[2] = {0, 0};
};

// L-shape fit (Zhang et al. 2017, closeness criterion, 1 degree steps) of bird's-eye points.
LShape FitLShapeAxes(const std::vector<Eigen::Vector2d>& points);

// Grows the observed rectangle to `size` on the sides facing away from `sensor` (both ends of a
// side seen face-on). Which axis takes the length: the assignment under which no observed side
// exceeds the size, then the one whose size best matches the longer observed side.
Rectangle CompleteRectangle(const LShape& shape, const Eigen::Vector2d& sensor,
                            const ClassSize& size);

// FitLShapeAxes + CompleteRectangle.
Rectangle FitLShape(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& sensor,
                    const ClassSize& prior);

}  // namespace heed::perception
