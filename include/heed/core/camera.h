// A camera's projection of lidar points, a 2-D detection box in its image and the typical sizes
// of the finer vehicle classes detectors name: the plain types that the readers (io: KITTI
// calibration, boxes CSV; recordings) hand to the lidar-camera localiser (perception), here
// below both.
#pragma once

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <string_view>

#include "heed/core/drive.h"

namespace heed {

// One camera: pixels from lidar points, and the depth along its optical axis.
struct CameraModel {
  std::string name;
  Eigen::Matrix<double, 3, 4> image_from_lidar = Eigen::Matrix<double, 3, 4>::Zero();
  Eigen::Matrix4d camera_from_lidar = Eigen::Matrix4d::Identity();  // z = depth
  int width = 0;
  int height = 0;
};

struct Box2D {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;  // pixels
  ObjectClass cls = ObjectClass::kVehicle;
  double score = 1.0;
  int camera = 0;  // index into the cameras
  // Typical size for a finer detector class (truck, bus, van...); zero = the class's default.
  double length_m = 0.0;
  double width_m = 0.0;
};

struct ClassSize {
  double length_m = 0.0;
  double width_m = 0.0;
};

// The typical size of a finer vehicle type a detector may name (van 5.0 x 1.9 m, truck 10 x 2.5,
// bus 12 x 2.55, tram 15 x 2.6; case and blanks ignored), or nullopt: the vehicle class size
// applies.
std::optional<ClassSize> FinerVehicleSize(std::string_view type);

}  // namespace heed
