#include "heed/io/kitti.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace heed::io {
namespace {

// Calls fn(line_stream, line_number) for every non-empty line of `path`; stops at its first
// error. The KITTI text files (calib, labels, poses) are all read this way.
template <typename Fn>
Status ForEachLine(const std::string& path, Fn&& fn) {
  std::ifstream in(path);
  if (!in) return IoError(path + ": cannot open");
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::istringstream ss(line);
    HEED_RETURN_IF_ERROR(fn(ss, n));
  }
  return Status::Ok();
}

}  // namespace

Eigen::Matrix4d KittiCalib::VehicleFromVelo() const {
  Eigen::Matrix4d m;
  m << 0, 0, 1, 0, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, 1;
  return m * RectFromVelo();
}

CameraModel KittiCalib::Camera2() const {
  CameraModel c;
  c.name = "image_02";
  c.image_from_lidar = P2 * RectFromVelo();
  c.camera_from_lidar = RectFromVelo();
  c.width = 1242;
  c.height = 375;
  return c;
}

Result<KittiCalib> ReadKittiCalib(const std::string& path) {
  KittiCalib k;
  bool have_p2 = false, have_r0 = false, have_tr = false;
  HEED_RETURN_IF_ERROR(ForEachLine(path, [&](std::istringstream& ss, size_t n) -> Status {
    std::string key;
    ss >> key;
    std::vector<double> v;
    double x = 0;
    while (ss >> x) v.push_back(x);
    auto need = [&](size_t count) -> Status {
      if (v.size() != count) {
        return InvalidInput(
            fmt::format("{}:{}: {} needs {} numbers, got {}", path, n, key, count, v.size()));
      }
      for (double d : v) {
        if (!std::isfinite(d))
          return InvalidInput(fmt::format("{}:{}: {} not finite", path, n, key));
      }
      return {};
    };
    if (key == "P2:") {
      HEED_RETURN_IF_ERROR(need(12));
      for (int i = 0; i < 12; ++i) k.P2(i / 4, i % 4) = v[static_cast<size_t>(i)];
      have_p2 = true;
    } else if (key == "R0_rect:" || key == "R_rect") {
      HEED_RETURN_IF_ERROR(need(9));
      for (int i = 0; i < 9; ++i) k.R0(i / 3, i % 3) = v[static_cast<size_t>(i)];
      have_r0 = true;
    } else if (key == "Tr_velo_to_cam:" || key == "Tr_velo_cam") {
      HEED_RETURN_IF_ERROR(need(12));
      for (int i = 0; i < 12; ++i) k.cam_from_velo(i / 4, i % 4) = v[static_cast<size_t>(i)];
      have_tr = true;
    }
    return Status::Ok();
  }));
  if (!have_p2 || !have_r0 || !have_tr) {
    return InvalidInput(path + ": missing " +
                        (!have_p2   ? "P2"
                         : !have_r0 ? "R0_rect"
                                    : "Tr_velo_to_cam"));
  }
  return k;
}

Result<std::vector<KittiObject>> ReadKittiLabels(const std::string& path) {
  std::vector<KittiObject> out;
  HEED_RETURN_IF_ERROR(ForEachLine(path, [&](std::istringstream& ss, size_t n) -> Status {
    KittiObject o;
    double alpha = 0;
    ss >> o.frame >> o.track >> o.type >> o.truncated >> o.occluded >> alpha >> o.x1 >> o.y1 >>
        o.x2 >> o.y2 >> o.h >> o.w >> o.l >> o.X >> o.Y >> o.Z >> o.ry;
    if (!ss) return InvalidInput(fmt::format("{}:{}: not a KITTI label row (17 fields)", path, n));
    if (o.type == "DontCare") return Status::Ok();
    if (!out.empty() && o.frame < out.back().frame) {
      return InvalidInput(fmt::format("{}:{}: frames go backwards", path, n));
    }
    out.push_back(o);
    return Status::Ok();
  }));
  return out;
}

ObjectClass KittiObjectClass(const std::string& type) {
  if (type == "Pedestrian" || type.rfind("Person", 0) == 0) return ObjectClass::kPedestrian;
  if (type == "Cyclist") return ObjectClass::kCyclist;
  return ObjectClass::kVehicle;
}

Result<std::vector<Eigen::Matrix<double, 3, 4>>> ReadKittiPoses(const std::string& path) {
  std::vector<Eigen::Matrix<double, 3, 4>> poses;
  HEED_RETURN_IF_ERROR(ForEachLine(path, [&](std::istringstream& ss, size_t n) -> Status {
    Eigen::Matrix<double, 3, 4> m;
    for (int i = 0; i < 12; ++i) ss >> m(i / 4, i % 4);
    if (!ss || !m.allFinite())
      return InvalidInput(fmt::format("{}:{}: expected 12 numbers", path, n));
    poses.push_back(m);
    return Status::Ok();
  }));
  return poses;
}

Result<std::vector<std::string>> ListKittiSequences(const std::string& kitti_dir) {
  std::vector<std::string> seqs;
  std::error_code ec;
  for (const auto& e :
       std::filesystem::directory_iterator(std::filesystem::path(kitti_dir) / "label_02", ec)) {
    if (e.path().extension() == ".txt") seqs.push_back(e.path().stem().string());
  }
  std::sort(seqs.begin(), seqs.end());
  if (seqs.empty()) return IoError(kitti_dir + "/label_02: no sequences found");
  return seqs;
}

Result<std::vector<std::string>> KittiSequencesOrAll(const std::string& kitti_dir,
                                                     const std::vector<std::string>& requested) {
  if (!requested.empty()) return requested;
  return ListKittiSequences(kitti_dir);
}

Result<std::vector<Eigen::Vector3d>> ReadKittiVelodyne(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return IoError(path + ": cannot open" +
                   (std::filesystem::exists(path) ? "" : " (no such file)"));
  }
  in.seekg(0, std::ios::end);
  const auto bytes = static_cast<long long>(in.tellg());
  in.seekg(0);
  if (bytes < 0) return IoError(path + ": cannot read its size");
  if (bytes == 0) return InvalidInput(path + ": empty point cloud (0 bytes)");
  if (bytes % 16 != 0) {
    return InvalidInput(
        fmt::format("{}: truncated point cloud: {} bytes is not a whole number of 16-byte points "
                    "(float32 x, y, z, reflectance); the last {} bytes are cut",
                    path, bytes, bytes % 16));
  }
  std::vector<float> raw(static_cast<size_t>(bytes / 4));
  if (!in.read(reinterpret_cast<char*>(raw.data()), bytes)) {
    return IoError(path + ": read failed");
  }
  std::vector<Eigen::Vector3d> points;
  points.reserve(raw.size() / 4);
  for (size_t i = 0; i + 3 < raw.size(); i += 4)
    points.emplace_back(raw[i], raw[i + 1], raw[i + 2]);
  return points;
}

}  // namespace heed::io
