#include "src/ingest/ego_reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "heed/core/angles.h"
#include "heed/ingest/geo.h"

namespace heed::ingest::internal {

using recording::RawMessage;

Status EgoReader::Open() {
  const EgoRole& role = map_.ego;
  if (!role.pose.empty() && !role.parent.empty()) {
    kind_ = Kind::kTf;
    tf_parent_ = StripSlash(role.parent);
    tf_child_ = StripSlash(role.child);
    for (const bool is_static : {false, true}) {
      const std::string topic = is_static ? "/tf_static" : role.pose;
      if (is_static && topic == role.pose) continue;
      auto s = sources_.Open(is_static ? "ego.pose static" : "ego.pose", topic,
                             {"tf2_msgs/TFMessage"}, is_static);
      if (!s) return s.status();
      if (!*s) continue;
      HEED_RETURN_IF_ERROR(sources_.CompileTf(s->get()));
      if (is_static) {
        sources_.Add(std::move(*s), [this](Source* x, const RawMessage& m) {
          ReadTfMessage(*x, m, &tf_);
          return Status::Ok();
        });
      } else {
        sources_.Add(std::move(*s),
                     [this](Source* x, const RawMessage& m) { return TfMessage(x, m); });
      }
    }
  } else if (!role.pose.empty()) {
    std::vector<std::string> types = EgoPoseTypes();
    types.push_back("tf2_msgs/TFMessage");  // accepted here to say what the map lacks
    auto s = sources_.Open("ego.pose", role.pose, types);
    if (!s) return s.status();
    const std::string& type = (*s)->type;
    if (type == "tf2_msgs/TFMessage") {
      return InvalidInput(
          fmt::format("{}: topic {} (ego.pose) is a /tf topic: the topic map "
                      "must name its 'parent' and 'child' frames",
                      sources_.path(), role.pose));
    }
    kind_ = type == "nav_msgs/Odometry"           ? Kind::kOdometry
            : type == "geometry_msgs/PoseStamped" ? Kind::kPose
                                                  : Kind::kPoseCov;
    HEED_RETURN_IF_ERROR(sources_.Compile(s->get(), EgoPosePaths(type)));
    sources_.Add(std::move(*s),
                 [this](Source* x, const RawMessage& m) { return PoseMessage(x, m); });
  } else {
    auto f = sources_.Open("ego.fix", role.fix, {"sensor_msgs/NavSatFix"});
    if (!f) return f.status();
    HEED_RETURN_IF_ERROR(
        sources_.Compile(f->get(), {"latitude", "longitude", "altitude", "status.status"}));
    sources_.Add(std::move(*f),
                 [this](Source* x, const RawMessage& m) { return FixMessage(x, m); });
    auto i = sources_.Open("ego.imu", role.imu, {"sensor_msgs/Imu"});
    if (!i) return i.status();
    std::vector<std::string> paths = {"orientation.x", "orientation.y", "orientation.z",
                                      "orientation.w"};
    const bool mount_tf = role.imu_mount == EgoRole::ImuMount::kTf;
    if (mount_tf) paths.push_back("header.frame_id");
    HEED_RETURN_IF_ERROR(sources_.Compile(i->get(), paths));
    sources_.Add(std::move(*i),
                 [this](Source* x, const RawMessage& m) { return ImuMessage(x, m); });
    if (mount_tf) {
      auto t = sources_.Open("ego.imu_mount", "/tf_static", {"tf2_msgs/TFMessage"});
      if (!t) return t.status();
      HEED_RETURN_IF_ERROR(sources_.CompileTf(t->get()));
      (*t)->role = "ego.pose static";  // /tf_static, shared with objects.boxes
      sources_.Add(std::move(*t), [this](Source* x, const RawMessage& m) {
        ReadTfMessage(*x, m, &tf_);
        return Status::Ok();
      });
    }
  }
  return Status::Ok();
}

Status EgoReader::Add(Source* s, const EgoPose& e, bool replace_equal) {
  if (replace_equal && !ego_.empty() && ego_.back().t == e.t) {
    ego_.back() = e;
    return Status::Ok();
  }
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, e.t, true));
  ego_.push_back(e);
  return Status::Ok();
}

Status EgoReader::PoseMessage(Source* s, const RawMessage& m) {
  EgoPose e;
  e.t = s->Time(m);
  e.x_m = s->Value(0);
  e.y_m = s->Value(1);
  const auto q = ToEuler({s->Value(2), s->Value(3), s->Value(4), s->Value(5)});
  if (!std::isfinite(e.x_m) || !std::isfinite(e.y_m) || !q) {
    // A non-finite mapped number counts as missing: no pose at this time.
    return sources_.CheckTime(s, e.t, true);
  }
  e.heading_rad = q->yaw;
  if (kind_ == Kind::kOdometry && std::isfinite(s->Value(6))) e.speed_mps = s->Value(6);
  return Add(s, e, false);
}

Status EgoReader::TfMessage(Source* s, const RawMessage& m) {
  bool chain_updated = false;
  double chain_t = -std::numeric_limits<double>::infinity();
  ReadTfMessage(*s, m, &tf_, [&](const std::string& child, double t) {
    // Is this edge on the chain child -> ... -> parent?
    if (tf_.OnChain(tf_parent_, tf_child_, child)) {
      chain_updated = true;
      chain_t = std::max(chain_t, t);
    }
  });
  if (!chain_updated) return Status::Ok();
  const auto total = tf_.Chain(tf_parent_, tf_child_);
  if (!total) return Status::Ok();  // chain not complete (yet)
  const auto e = ToEuler(total->q);
  if (!e) return Status::Ok();
  EgoPose pose;
  pose.t = chain_t;
  pose.x_m = total->tx;
  pose.y_m = total->ty;
  pose.heading_rad = e->yaw;
  // Several transforms of one time (one per edge of the chain): the last, complete one counts.
  return Add(s, pose, true);
}

Status EgoReader::FixMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, t, true));
  const double lat = s->Value(0), lon = s->Value(1), alt = s->Value(2), status = s->Value(3);
  // status.status < 0: no fix.
  if (!(status >= 0) || !std::isfinite(lat) || !std::isfinite(lon)) return Status::Ok();
  fixes_.push_back({t, lat, lon, std::isfinite(alt) ? alt : 0.0});
  return Status::Ok();
}

Status EgoReader::ImuMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, t, true));
  const Quat q{s->Value(0), s->Value(1), s->Value(2), s->Value(3)};
  const EgoRole& ego = map_.ego;
  if (ego.imu_mount == EgoRole::ImuMount::kTf) {
    // base_link <- imu comes from /tf_static, possibly later: kept raw until the end.
    if (imu_frame_.empty()) imu_frame_ = StripSlash(s->out.strings[s->time_slots + 4]);
    imu_q_.emplace_back(t, q);
    return Status::Ok();
  }
  // world <- base = (world <- imu) * (base <- imu)^-1.
  const Quat base = ego.imu_mount == EgoRole::ImuMount::kAngles
                        ? Mul(q, Conjugate(FromRpyDeg(ego.imu_mount_rpy_deg)))
                        : q;
  if (const auto e = ToEuler(base)) imu_yaw_.emplace_back(t, e->yaw);
  return Status::Ok();
}

Status EgoReader::FinishFromFix() {
  const std::string& path = sources_.path();
  if (!imu_q_.empty()) {
    const std::string parent = StripSlash(map_.ego.imu_parent);
    const std::string child =
        map_.ego.imu_child.empty() ? imu_frame_ : StripSlash(map_.ego.imu_child);
    const auto m = tf_.Lookup(parent, child);
    if (!m) {
      return InvalidInput(
          fmt::format("{}: topic {} (ego.imu_mount): no transform {} <- {} in "
                      "/tf_static",
                      path, map_.ego.imu, parent, child.empty() ? "(no frame_id)" : child));
    }
    const Eigen::Quaterniond r(Eigen::Matrix3d(m->topLeftCorner<3, 3>()));
    const Quat mount{r.x(), r.y(), r.z(), r.w()};
    for (const auto& [t, q] : imu_q_) {
      if (const auto e = ToEuler(Mul(q, Conjugate(mount)))) imu_yaw_.emplace_back(t, e->yaw);
    }
    imu_q_.clear();
  }
  if (fixes_.empty()) {
    return InvalidInput(
        fmt::format("{}: topic {} (ego.fix): no message with a valid fix", path, map_.ego.fix));
  }
  if (imu_yaw_.empty()) {
    return InvalidInput(
        fmt::format("{}: topic {} (ego.imu): no message with an orientation", path, map_.ego.imu));
  }
  const LocalTangentPlane plane(fixes_[0].lat, fixes_[0].lon, fixes_[0].alt);
  size_t j = 0;
  for (const Fix& f : fixes_) {
    EgoPose e;
    e.t = f.t;
    const Vec2 p = plane.EastNorth(f.lat, f.lon, f.alt);
    e.x_m = p.x;
    e.y_m = p.y;
    // The IMU heading interpolated at the fix time (shortest way round), clamped at the ends.
    while (j + 1 < imu_yaw_.size() && imu_yaw_[j + 1].first <= f.t) ++j;
    if (f.t <= imu_yaw_.front().first || j + 1 >= imu_yaw_.size()) {
      e.heading_rad = f.t <= imu_yaw_.front().first ? imu_yaw_.front().second : imu_yaw_[j].second;
    } else {
      const auto& a = imu_yaw_[j];
      const auto& b = imu_yaw_[j + 1];
      const double u = (f.t - a.first) / (b.first - a.first);
      e.heading_rad = WrapRad(a.second + u * WrapRad(b.second - a.second));
    }
    ego_.push_back(e);
  }
  return Status::Ok();
}

Status EgoReader::Finish() {
  if (!fixes_.empty() || !imu_yaw_.empty() || !imu_q_.empty()) {
    HEED_RETURN_IF_ERROR(FinishFromFix());
  }
  if (ego_.empty()) {
    return InvalidInput(fmt::format(
        "{}: topic {} (ego): no pose could be read{}", sources_.path(),
        map_.ego.pose.empty() ? map_.ego.fix : map_.ego.pose,
        kind_ == Kind::kTf
            ? fmt::format(" (no chain {} -> {} in the transforms)", tf_parent_, tf_child_)
            : ""));
  }
  return Status::Ok();
}

}  // namespace heed::ingest::internal
