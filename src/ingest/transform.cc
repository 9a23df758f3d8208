#include "heed/ingest/transform.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

namespace heed::ingest {

std::optional<Euler> ToEuler(Quat q) {
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (!std::isfinite(n) || n < 1e-9) return std::nullopt;
  q = {q.x / n, q.y / n, q.z / n, q.w / n};
  Euler e;
  e.yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
  e.pitch = std::asin(std::clamp(2.0 * (q.w * q.y - q.z * q.x), -1.0, 1.0));
  e.roll = std::atan2(2.0 * (q.w * q.x + q.y * q.z), 1.0 - 2.0 * (q.x * q.x + q.y * q.y));
  return e;
}

Quat Mul(const Quat& a, const Quat& b) {
  return {
      a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
      a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

Quat Conjugate(const Quat& q) { return {-q.x, -q.y, -q.z, q.w}; }

void Rotate(const Quat& q, double v[3]) {
  const Quat p{v[0], v[1], v[2], 0.0};
  const Quat r = Mul(Mul(q, p), Quat{-q.x, -q.y, -q.z, q.w});
  v[0] = r.x;
  v[1] = r.y;
  v[2] = r.z;
}

Quat FromRpyDeg(const double rpy_deg[3]) {
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  const double r = rpy_deg[0] / kRadToDeg / 2, p = rpy_deg[1] / kRadToDeg / 2,
               y = rpy_deg[2] / kRadToDeg / 2;
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p),
               cy = std::cos(y), sy = std::sin(y);
  return {sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
          cr * cp * cy + sr * sp * sy};
}

Transform Compose(const Transform& a, const Transform& b) {
  double t[3] = {b.tx, b.ty, b.tz};
  Rotate(a.q, t);
  Transform r;
  r.q = Mul(a.q, b.q);
  r.tx = a.tx + t[0];
  r.ty = a.ty + t[1];
  r.tz = a.tz + t[2];
  return r;
}

Eigen::Matrix4d ToMatrix(const Transform& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::Quaterniond(t.q.w, t.q.x, t.q.y, t.q.z).toRotationMatrix();
  m(0, 3) = t.tx;
  m(1, 3) = t.ty;
  m(2, 3) = t.tz;
  return m;
}

Eigen::Matrix4d RowMajor(const std::array<double, 16>& a) {
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) m(i, j) = a[static_cast<size_t>(4 * i + j)];
  }
  return m;
}

std::string StripSlash(std::string_view f) {
  while (!f.empty() && f.front() == '/') f.remove_prefix(1);
  return std::string(f);
}

void TransformBuffer::Set(const std::string& parent, const std::string& child,
                          const Transform& tf) {
  edges_[child] = Edge{parent, tf};
}

bool TransformBuffer::OnChain(const std::string& parent, const std::string& child,
                              const std::string& frame) const {
  std::string f = child;
  for (size_t hops = 0; hops < 64 && f != parent; ++hops) {
    if (f == frame) return true;
    auto it = edges_.find(f);
    if (it == edges_.end()) break;
    f = it->second.parent;
  }
  return false;
}

std::optional<Transform> TransformBuffer::Chain(const std::string& parent,
                                                const std::string& child) const {
  std::vector<const Transform*> chain;
  std::string f = child;
  for (size_t hops = 0; f != parent; ++hops) {
    auto it = edges_.find(f);
    if (it == edges_.end() || hops > 64) return std::nullopt;  // not complete (yet)
    chain.push_back(&it->second.tf);
    f = it->second.parent;
  }
  Transform total;
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) total = Compose(total, **it);
  return total;
}

std::optional<Eigen::Matrix4d> TransformBuffer::Lookup(const std::string& target,
                                                       const std::string& source) const {
  // Each frame's ancestors with ancestor_from_frame, up to the root of its tree.
  auto ancestors = [&](const std::string& frame) {
    std::vector<std::pair<std::string, Eigen::Matrix4d>> up = {
        {frame, Eigen::Matrix4d::Identity()}};
    for (size_t hops = 0; hops < 64; ++hops) {
      auto it = edges_.find(up.back().first);
      if (it == edges_.end()) break;
      up.emplace_back(it->second.parent, ToMatrix(it->second.tf) * up.back().second);
    }
    return up;
  };
  const auto from_source = ancestors(source), from_target = ancestors(target);
  for (const auto& [frame, anc_from_source] : from_source) {
    for (const auto& [f2, anc_from_target] : from_target) {
      if (f2 == frame) return Eigen::Matrix4d(anc_from_target.inverse() * anc_from_source);
    }
  }
  return std::nullopt;
}

}  // namespace heed::ingest
