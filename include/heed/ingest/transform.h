// Rigid transforms between the frames of a recording (docs/method.md M10), and the buffer of the
// latest transform of each frame that /tf and /tf_static give, shared by the role readers (the
// ego's /tf chain and IMU mount, the lidar's extrinsics), as cartographer's transform/ is.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>

namespace heed::ingest {

// A rotation as a quaternion (x, y, z, w); the identity by default.
struct Quat {
  double x = 0, y = 0, z = 0, w = 1;
};

// Z-Y-X (yaw, pitch, roll) of a rotation, radians.
struct Euler {
  double yaw, pitch, roll;
};
// nullopt when the quaternion is not finite or (near) zero; it need not be normalised.
std::optional<Euler> ToEuler(Quat q);

Quat Mul(const Quat& a, const Quat& b);   // a * b
Quat Conjugate(const Quat& q);            // the inverse of a unit quaternion
void Rotate(const Quat& q, double v[3]);  // v <- q v q*
// The rotation of Z-Y-X angles [roll, pitch, yaw] in degrees.
Quat FromRpyDeg(const double rpy_deg[3]);

// A rigid transform parent <- child: rotation (unit quaternion), then translation.
struct Transform {
  Quat q;
  double tx = 0, ty = 0, tz = 0;
};
// a * b: b expressed in a's child frame, result in a's parent frame.
Transform Compose(const Transform& a, const Transform& b);
Eigen::Matrix4d ToMatrix(const Transform& t);
Eigen::Matrix4d RowMajor(const std::array<double, 16>& a);  // a 4x4 matrix given row by row

// A frame name without its leading '/' ("/base_link" and "base_link" are one frame).
std::string StripSlash(std::string_view frame);

// The latest transform of each child frame to its parent: the tree of frames as far as the
// transforms read so far give it. Chains are followed at most 64 hops (a cycle ends there).
class TransformBuffer {
 public:
  // Sets (replaces) child's transform parent <- child.
  void Set(const std::string& parent, const std::string& child, const Transform& tf);
  // Whether `frame` is one of the frames on the way from `child` up to `parent` (`parent`
  // itself excluded) as far as the tree is known.
  bool OnChain(const std::string& parent, const std::string& child, const std::string& frame) const;
  // parent <- ... <- child composed along the tree; nullopt while the chain is incomplete.
  std::optional<Transform> Chain(const std::string& parent, const std::string& child) const;
  // target_from_source through the frames' common ancestor, or nullopt (not connected).
  std::optional<Eigen::Matrix4d> Lookup(const std::string& target, const std::string& source) const;

 private:
  struct Edge {
    std::string parent;
    Transform tf;
  };
  std::map<std::string, Edge> edges_;
};

}  // namespace heed::ingest
