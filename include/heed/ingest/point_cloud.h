// Lidar and camera messages of a recording for the boxes + point cloud objects source
// (docs/method.md M10): sensor_msgs/PointCloud2 points and a sensor_msgs/CameraInfo camera, decoded
// at run time.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/perception/lidar_camera.h"
#include "heed/recording/message.h"

namespace heed::ingest {

// x, y, z of every point of a decoded PointCloud2 (`msg` from Decode()), read straight from the
// message's data view by the fields' names, offsets and datatypes (any numeric PointField type;
// is_bigendian, point_step, row_step and height > 1 honoured). Points with a non-finite
// coordinate are left out (an unorganised or not-dense cloud). Errors name the field: no x/y/z,
// a count of 0, an offset past point_step, data shorter than height x row_step.
Result<std::vector<Eigen::Vector3d>> PointCloudXyz(const recording::Value& msg);

// A sensor_msgs/CameraInfo: pixels = P * R * camera_from_lidar (R rectifies, P projects),
// depth along the rectified optical axis.
struct CameraCalibration {
  Eigen::Matrix<double, 3, 4> projection = Eigen::Matrix<double, 3, 4>::Zero();  // P
  Eigen::Matrix4d rectification = Eigen::Matrix4d::Identity();                  // R
  int width = 0, height = 0;
  std::string frame_id;  // header.frame_id
  perception::CameraModel Camera(const Eigen::Matrix4d& camera_from_lidar) const;
};

// A decoded CameraInfo (ROS 1 K/R/P or ROS 2 k/r/p fields). An all-zero R (not rectified) is the
// identity. Errors name the field: a missing, non-finite or all-zero P, a bad R, a zero width or
// height.
Result<CameraCalibration> ReadCameraInfo(const recording::Value& msg);

}  // namespace heed::ingest
