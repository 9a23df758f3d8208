// Internal to heed_ingest: the pieces of the role conversion (docs/method.md M10) shared by the
// batch conversion (to_drive.cc and the role readers) and the streaming one of the live node
// (live_roles.cc).
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/drive.h"
#include "heed/ingest/topic_map.h"
#include "heed/ingest/transform.h"

namespace heed::ingest::internal {

// "nav_msgs/msg/Odometry" (ROS 2) and "nav_msgs/Odometry" (ROS 1) are the same type.
inline std::string BaseType(const std::string& t) {
  const size_t p = t.find("/msg/");
  if (p == std::string::npos) return t;
  return t.substr(0, p) + "/" + t.substr(p + 5);
}

inline double SecNsec(double sec, double nsec) { return sec + nsec * 1e-9; }

inline double LogTime(int64_t ns) {
  return SecNsec(static_cast<double>(ns / 1000000000), static_cast<double>(ns % 1000000000));
}

inline std::string FormatLabel(double v) {
  if (std::nearbyint(v) == v && std::fabs(v) < 9e15) {
    return fmt::format("{}", static_cast<int64_t>(v));
  }
  return fmt::format("{}", v);
}

// The head sample of time t from the orientation quaternion (x, y, z, w) of a head pose message.
inline HeadSample HeadFromQuat(double t, Quat q) {
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  HeadSample h;
  h.t = t;
  if (const auto e = ToEuler(q)) {
    h.yaw_deg = e->yaw * kRadToDeg;
    h.pitch_deg = -e->pitch * kRadToDeg;  // REP 103 pitch is nose down; head.csv: up positive
    h.roll_deg = e->roll * kRadToDeg;
  }
  return h;
}

// One object of an objects message: `v`/`str` in the element layout class, x, y, then id,
// width, length for those the map names. False when the position is not finite (missing).
inline bool ObjectFromFields(const ObjectsRole& role, double t, const double* v,
                             const std::string_view* str, Detection* out) {
  const ObjectFields& f = role.fields;
  size_t k = 3;
  Detection d;
  d.t = t;
  const std::string label = !str[0].empty()         ? std::string(str[0])
                            : std::isfinite(v[0]) ? FormatLabel(v[0])
                                                  : std::string();
  const auto it = role.class_map.find(label);
  d.cls = ParseObjectClass(it != role.class_map.end() ? it->second : label);
  d.x_m = v[1];
  d.y_m = v[2];
  if (!f.id.empty()) {
    const double id = v[k++];
    if (std::isfinite(id)) d.id = static_cast<int64_t>(id);
  }
  if (!f.width.empty()) {
    d.width_m = std::isfinite(v[k]) ? v[k] : kNaN;
    ++k;
  }
  if (!f.length.empty() && std::isfinite(v[k])) d.length_m = v[k];
  if (!std::isfinite(d.x_m) || !std::isfinite(d.y_m)) return false;
  *out = d;
  return true;
}

// The types that can play head.pose, and the orientation's paths (x, y, z, w) in `base_type`.
inline const std::vector<std::string>& HeadPoseTypes() {
  static const std::vector<std::string> types = {"geometry_msgs/PoseStamped",
                                                 "geometry_msgs/QuaternionStamped"};
  return types;
}
inline std::vector<std::string> HeadPosePaths(const std::string& base_type) {
  const std::string q =
      base_type == "geometry_msgs/PoseStamped" ? "pose.orientation" : "quaternion";
  return {q + ".x", q + ".y", q + ".z", q + ".w"};
}

// The pose types that can play ego.pose, and their paths: position x, y, orientation x, y, z,
// w, and for Odometry the forward speed.
inline const std::vector<std::string>& EgoPoseTypes() {
  static const std::vector<std::string> types = {"nav_msgs/Odometry", "geometry_msgs/PoseStamped",
                                                 "geometry_msgs/PoseWithCovarianceStamped"};
  return types;
}
inline std::vector<std::string> EgoPosePaths(const std::string& base_type) {
  const std::string p = base_type == "geometry_msgs/PoseStamped" ? "pose" : "pose.pose";
  std::vector<std::string> paths = {p + ".position.x",    p + ".position.y",
                                    p + ".orientation.x", p + ".orientation.y",
                                    p + ".orientation.z", p + ".orientation.w"};
  if (base_type == "nav_msgs/Odometry") paths.push_back("twist.twist.linear.x");
  return paths;
}

// The element paths of the objects role, in the layout ObjectFromFields reads.
inline std::vector<std::string> ObjectPaths(const ObjectsRole& role) {
  const ObjectFields& f = role.fields;
  std::vector<std::string> el = {f.cls, f.x, f.y};
  for (const std::string* p : {&f.id, &f.width, &f.length}) {
    if (!p->empty()) el.push_back(*p);
  }
  return el;
}

}  // namespace heed::ingest::internal
