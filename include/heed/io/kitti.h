// Readers for the KITTI tracking benchmark's files: calib/, label_02/ and poses/ SEQ.txt.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

#include "heed/core/camera.h"
#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::io {

struct KittiCalib {
  Eigen::Matrix<double, 3, 4> P2 = Eigen::Matrix<double, 3, 4>::Zero();
  Eigen::Matrix4d R0 = Eigen::Matrix4d::Identity();             // R0_rect
  Eigen::Matrix4d cam_from_velo = Eigen::Matrix4d::Identity();  // Tr_velo_to_cam
  // Rectified camera-0 coordinates from the lidar's.
  Eigen::Matrix4d RectFromVelo() const { return R0 * cam_from_velo; }
  // The vehicle frame (x = Z, y = -X, z = -Y of rectified camera 0) from the lidar's.
  Eigen::Matrix4d VehicleFromVelo() const;
  CameraModel Camera2() const;
};

Result<KittiCalib> ReadKittiCalib(const std::string& path);

struct KittiObject {
  int frame = 0;
  int64_t track = -1;
  std::string type;
  double truncated = 0.0;
  int occluded = 0;
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;  // 2D box in image 2
  double h = 0, w = 0, l = 0;             // metres
  double X = 0, Y = 0, Z = 0;             // bottom centre, rectified camera 0
  double ry = 0;                          // rotation about camera y
};

// label_02/SEQ.txt without the DontCare rows.
Result<std::vector<KittiObject>> ReadKittiLabels(const std::string& path);

// KITTI types to heed's classes: Pedestrian, Person* -> pedestrian, Cyclist -> cyclist,
// everything else (Car, Van, Truck, Tram, Misc) -> vehicle.
ObjectClass KittiObjectClass(const std::string& type);

// poses/SEQ.txt: one row-major 3x4 [R|t] per frame (camera of that frame in frame 0's camera).
Result<std::vector<Eigen::Matrix<double, 3, 4>>> ReadKittiPoses(const std::string& path);

// A KITTI velodyne scan (velodyne_points/data/NNNNNNNNNN.bin, object/velodyne/NNNNNN.bin):
// float32 x, y, z, reflectance per point, little-endian, lidar frame. An empty or truncated file
// is an error naming it.
Result<std::vector<Eigen::Vector3d>> ReadKittiVelodyne(const std::string& path);

// The sequences of a KITTI tracking folder: the stems of label_02/*.txt, sorted.
Result<std::vector<std::string>> ListKittiSequences(const std::string& kitti_dir);
// `requested` when it names any, else every sequence (ListKittiSequences).
Result<std::vector<std::string>> KittiSequencesOrAll(const std::string& kitti_dir,
                                                     const std::vector<std::string>& requested);

}  // namespace heed::io
