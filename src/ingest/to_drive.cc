#include "heed/ingest/to_drive.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <deque>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <numbers>
#include <optional>

#include "heed/core/angles.h"
#include "heed/io/drive_folder.h"
#include "heed/ingest/geo.h"
#include "heed/ingest/image_head.h"
#include "heed/recording/message.h"
#include "heed/ingest/point_cloud.h"
#include "heed/tracking/track_detections.h"
#include "src/ingest/roles_internal.h"

namespace heed::ingest {

using recording::Decode;
using recording::FieldReader;
using recording::MessageSchema;
using recording::MessageTime;
using recording::OpenRecording;
using recording::ParseSchema;
using recording::RawMessage;
using recording::Recording;
using recording::TopicInfo;
using recording::Value;
using recording::WireFormat;
namespace fs = std::filesystem;

namespace {

using internal::BaseType;
using internal::FormatLabel;
using internal::LogTime;
using internal::Quat;
using internal::SecNsec;
using internal::ToEuler;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

ImageHeadFactory g_image_head_factory = nullptr;

// A rigid transform (rotation as a unit quaternion, translation).
struct Transform {
  Quat q;
  double tx = 0, ty = 0, tz = 0;
};
Quat Mul(const Quat& a, const Quat& b) {
  return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}
void Rotate(const Quat& q, double v[3]) {
  const Quat p{v[0], v[1], v[2], 0.0};
  const Quat r = Mul(Mul(q, p), Quat{-q.x, -q.y, -q.z, q.w});
  v[0] = r.x;
  v[1] = r.y;
  v[2] = r.z;
}
// a * b: b expressed in a's child frame, result in a's parent frame.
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

std::string StripSlash(std::string_view f) {
  while (!f.empty() && f.front() == '/') f.remove_prefix(1);
  return std::string(f);
}

// One topic read for one role.
struct Source {
  std::string role;  // "head.pose"
  int topic = -1;
  std::string topic_name, type;
  MessageSchema schema;
  FieldReader reader;
  FieldReader::Output out;
  int time_slots = 0;  // 0: log time; 2: header.stamp.sec and .nsec (ROS 1) / .nanosec (ROS 2)
  size_t index = 0;    // message index within the topic
  bool whole = false;  // decoded whole (images, clouds, camera info), not by `reader`
  double last_t = -std::numeric_limits<double>::infinity();
  bool have_last = false;

  double Time(const RawMessage& m) const {
    double t = 0;
    if (time_slots == 2) t = SecNsec(out.values[0], out.values[1]);
    // An unset stamp (0) or an unreadable one: the log time.
    if (time_slots == 0 || !std::isfinite(t) || t == 0.0) t = LogTime(m.log_time_ns);
    return t;
  }
  // Path i of the spec after the time paths.
  double Value(size_t i) const { return out.values[static_cast<size_t>(time_slots) + i]; }
};

class Converter {
 public:
  Converter(Recording& rec, const TopicMap& map, const ToDriveOptions& options)
      : rec_(rec), map_(map), options_(options) {}

  Result<RecordingDrive> Run();

 private:
  std::string Where(const Source& s) const {
    return fmt::format("{}: topic {} ({}, {})", rec_.path(), s.topic_name, s.role, s.type);
  }
  std::string WhereMessage(const Source& s) const {
    return fmt::format("{}: topic {} message {}", rec_.path(), s.topic_name, s.index);
  }

  // Finds the topic and parses its schema; checks the type against `types` (base names).
  Result<std::unique_ptr<Source>> Open(const std::string& role, const std::string& topic,
                                       const std::vector<std::string>& types,
                                       bool optional = false);
  // Compiles the reader: the time paths, then `paths`; an array with element paths.
  Status Compile(Source* s, std::vector<std::string> paths, const std::string& array = "",
                 const std::vector<std::string>& element_paths = {},
                 const std::string& map_key = "");
  // A tf2_msgs/TFMessage reader. Element layout: time (sec, nsec), frame_id, child_frame_id,
  // translation, rotation.
  Status CompileTf(Source* s);
  // Time order per topic: strictly increasing (head, ego) or non-decreasing (objects).
  Status CheckTime(Source* s, double t, bool strictly) const;

  Status Head(Source* s, const RawMessage& m);
  Status Images(Source* s, const RawMessage& m);
  Status EgoPoseMessage(Source* s, const RawMessage& m);
  Status TfMessage(Source* s, const RawMessage& m, bool is_static);
  Status FixMessage(Source* s, const RawMessage& m);
  Status ImuMessage(Source* s, const RawMessage& m);
  Status ObjectsMessage(Source* s, const RawMessage& m);
  Status BoxesMessage(Source* s, const RawMessage& m);
  Status CloudMessage(Source* s, const RawMessage& m);
  Status CameraInfoMessage(Source* s, const RawMessage& m);
  // Localises the pending box messages whose nearest cloud is known (all of them at the end).
  Status ResolveBoxes(bool at_end);
  // target_from_source through the transforms read so far, or nullopt.
  std::optional<Eigen::Matrix4d> LookupTf(const std::string& target,
                                          const std::string& source) const;
  Status OpenBoxCloud(const std::function<void(std::unique_ptr<Source>,
                                               std::function<Status(Source*, const RawMessage&)>)>&
                          add,
                      bool have_static_tf);
  Status AddEgo(Source* s, const EgoPose& e, bool replace_equal);
  Status FinishEgoFromFix();
  Status FinishObjects();

  Recording& rec_;
  const TopicMap& map_;
  const ToDriveOptions& options_;
  RecordingDrive result_;

  enum class EgoKind { kOdometry, kPose, kPoseCov, kTf } ego_kind_ = EgoKind::kPose;
  // TF: the latest transform of each child frame and its parent.
  struct Edge {
    std::string parent;
    Transform tf;
  };
  std::map<std::string, Edge> edges_;
  std::string tf_parent_, tf_child_;
  // Fix + IMU.
  struct Fix {
    double t, lat, lon, alt;
  };
  std::vector<Fix> fixes_;
  std::vector<std::pair<double, double>> imu_yaw_;  // t, yaw rad (of world <- imu <- base)
  std::vector<std::pair<double, Quat>> imu_q_;      // imu_mount tf: t, world <- imu (raw)
  std::string imu_frame_;                           // the first Imu's header.frame_id
  // Objects before the frame conversion / tracker.
  std::vector<Detection> objects_;
  std::unique_ptr<ImageHeadEstimator> images_;
  // Boxes + cloud: box messages waiting for their cloud, the recent clouds, the camera.
  struct BoxScan {
    double t;
    size_t index;  // message index on the boxes topic
    std::vector<perception::Box2D> boxes;
  };
  struct Cloud {
    double t;
    std::string frame;
    std::vector<Eigen::Vector3d> points;
  };
  std::deque<BoxScan> pending_boxes_;
  std::deque<Cloud> clouds_;
  std::optional<CameraCalibration> camera_;
  double last_box_t_ = -std::numeric_limits<double>::infinity();
  perception::LocaliserOptions localiser_;
};

Result<std::unique_ptr<Source>> Converter::Open(const std::string& role, const std::string& topic,
                                                const std::vector<std::string>& types,
                                                bool optional) {
  const int idx = rec_.FindTopic(topic);
  if (idx < 0) {
    if (optional) return std::unique_ptr<Source>();
    std::string list;
    for (const auto& t : rec_.topics()) list += (list.empty() ? "" : ", ") + t.name;
    return InvalidInput(fmt::format("{}: topic {} ({}) is not in the recording (topics: {})",
                                    rec_.path(), topic, role, list.empty() ? "none" : list));
  }
  const TopicInfo& info = rec_.topics()[static_cast<size_t>(idx)];
  if (!info.undecodable.empty()) return InvalidInput(rec_.path() + ": " + info.undecodable);
  auto s = std::make_unique<Source>();
  s->role = role;
  s->topic = idx;
  s->topic_name = topic;
  s->type = BaseType(info.type);
  if (!types.empty() && std::find(types.begin(), types.end(), s->type) == types.end()) {
    std::string list;
    for (const auto& t : types) list += (list.empty() ? "" : " or ") + t;
    return InvalidInput(fmt::format("{}: topic {} ({}): type {} cannot play this role (expected {})",
                                    rec_.path(), topic, role, info.type, list));
  }
  auto schema = ParseSchema(info.type, info.definition, info.format);
  if (!schema) {
    return InvalidInput(fmt::format("{}: topic {} ({}): message definition of {}: {}",
                                    rec_.path(), topic, role, info.type,
                                    schema.status().message()));
  }
  s->schema = std::move(*schema);
  return s;
}

Status Converter::Compile(Source* s, std::vector<std::string> paths, const std::string& array,
                          const std::vector<std::string>& element_paths,
                          const std::string& map_key) {
  std::vector<std::string> time;
  if (s->schema.root().has_header) {
    time = {"header.stamp.sec", s->schema.format == WireFormat::kRos1 ? "header.stamp.nsec"
                                                                        : "header.stamp.nanosec"};
  }
  s->time_slots = static_cast<int>(time.size());
  FieldReader::Spec spec;
  spec.paths = time;
  spec.paths.insert(spec.paths.end(), paths.begin(), paths.end());
  spec.array_path = array;
  spec.element_paths = element_paths;
  auto r = FieldReader::Compile(s->schema, spec);
  if (!r) {
    return InvalidInput(fmt::format("{}{}: {}", Where(*s),
                                    map_key.empty() ? "" : " (topic map key " + map_key + ")",
                                    r.status().message()));
  }
  s->reader = std::move(*r);
  return Status::Ok();
}

Status Converter::CompileTf(Source* s) {
  std::vector<std::string> el = {"header.stamp.sec", s->schema.format == WireFormat::kRos1
                                                         ? "header.stamp.nsec"
                                                         : "header.stamp.nanosec"};
  for (const char* p : {"header.frame_id", "child_frame_id", "transform.translation.x",
                        "transform.translation.y", "transform.translation.z",
                        "transform.rotation.x", "transform.rotation.y", "transform.rotation.z",
                        "transform.rotation.w"}) {
    el.push_back(p);
  }
  return Compile(s, {}, "transforms", el);
}

Status Converter::CheckTime(Source* s, double t, bool strictly) const {
  if (s->have_last) {
    if (t < s->last_t) {
      return InvalidInput(fmt::format("{}: time goes backwards ({:.6f} after {:.6f}); messages "
                                      "must be in time order",
                                      WhereMessage(*s), t, s->last_t));
    }
    if (strictly && t == s->last_t) {
      return InvalidInput(fmt::format("{}: duplicate time {:.6f}", WhereMessage(*s), t));
    }
  }
  s->last_t = t;
  s->have_last = true;
  return Status::Ok();
}

Status Converter::Head(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(CheckTime(s, t, true));
  const HeadSample h =
      internal::HeadFromQuat(t, {s->Value(0), s->Value(1), s->Value(2), s->Value(3)});
  result_.drive.head.push_back(h);
  return Status::Ok();
}

Status Converter::Images(Source* s, const RawMessage& m) {
  auto v = Decode(s->schema, m.data);
  if (!v) return InvalidInput(fmt::format("{}: {}", WhereMessage(*s), v.status().message()));
  ImageFrame f;
  f.t = MessageTime(s->schema, *v, m.log_time_ns);
  HEED_RETURN_IF_ERROR(CheckTime(s, f.t, true));
  const Value* data = v->Field("data");
  if (data == nullptr || data->kind != Value::Kind::kPrimitiveArray) {
    return InvalidInput(fmt::format("{}: field 'data' is not a byte array", WhereMessage(*s)));
  }
  f.data = data->bytes;
  auto str = [&](const char* name) -> std::string_view {
    const Value* x = v->Field(name);
    return x != nullptr && x->kind == Value::Kind::kString ? x->str : std::string_view();
  };
  auto num = [&](const char* name) -> uint32_t {
    const Value* x = v->Field(name);
    return x == nullptr ? 0 : static_cast<uint32_t>(x->AsDouble().value_or(0));
  };
  if (s->type == "sensor_msgs/CompressedImage") {
    f.compressed = true;
    f.format = str("format");
  } else {
    f.encoding = str("encoding");
    f.width = num("width");
    f.height = num("height");
    f.step = num("step");
    f.big_endian = num("is_bigendian") != 0;
  }
  const Status st = images_->Push(f);
  if (!st.ok()) return InvalidInput(fmt::format("{}: {}", WhereMessage(*s), st.message()));
  return Status::Ok();
}

Status Converter::AddEgo(Source* s, const EgoPose& e, bool replace_equal) {
  auto& ego = result_.drive.ego;
  if (replace_equal && !ego.empty() && ego.back().t == e.t) {
    ego.back() = e;
    return Status::Ok();
  }
  HEED_RETURN_IF_ERROR(CheckTime(s, e.t, true));
  ego.push_back(e);
  return Status::Ok();
}

Status Converter::EgoPoseMessage(Source* s, const RawMessage& m) {
  EgoPose e;
  e.t = s->Time(m);
  e.x_m = s->Value(0);
  e.y_m = s->Value(1);
  const auto q = ToEuler({s->Value(2), s->Value(3), s->Value(4), s->Value(5)});
  if (!std::isfinite(e.x_m) || !std::isfinite(e.y_m) || !q) {
    // A non-finite mapped number counts as missing: no pose at this time.
    return CheckTime(s, e.t, true);
  }
  e.heading_rad = q->yaw;
  if (ego_kind_ == EgoKind::kOdometry && std::isfinite(s->Value(6))) e.speed_mps = s->Value(6);
  return AddEgo(s, e, false);
}

Status Converter::TfMessage(Source* s, const RawMessage& m, bool is_static) {
  const auto& o = s->out;
  const size_t w = s->reader.spec().element_paths.size();
  bool chain_updated = false;
  double chain_t = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < o.elements; ++i) {
    const double* v = &o.element_values[i * w];
    const std::string_view* str = &o.element_strings[i * w];
    const size_t k = 2;
    double t = SecNsec(v[0], v[1]);
    if (!std::isfinite(t) || t == 0.0) t = LogTime(m.log_time_ns);
    const std::string parent = StripSlash(str[k]);
    const std::string child = StripSlash(str[k + 1]);
    Edge edge;
    edge.parent = parent;
    edge.tf.tx = v[k + 2];
    edge.tf.ty = v[k + 3];
    edge.tf.tz = v[k + 4];
    edge.tf.q = {v[k + 5], v[k + 6], v[k + 7], v[k + 8]};
    const double n = std::sqrt(edge.tf.q.x * edge.tf.q.x + edge.tf.q.y * edge.tf.q.y +
                               edge.tf.q.z * edge.tf.q.z + edge.tf.q.w * edge.tf.q.w);
    if (!std::isfinite(n) || n < 1e-9 || !std::isfinite(edge.tf.tx) ||
        !std::isfinite(edge.tf.ty) || !std::isfinite(edge.tf.tz)) {
      continue;
    }
    edge.tf.q = {edge.tf.q.x / n, edge.tf.q.y / n, edge.tf.q.z / n, edge.tf.q.w / n};
    edges_[child] = edge;
    if (!is_static) {
      // Is this edge on the chain child -> ... -> parent?
      std::string f = tf_child_;
      for (size_t hops = 0; hops < 64 && f != tf_parent_; ++hops) {
        if (f == child) {
          chain_updated = true;
          chain_t = std::max(chain_t, t);
          break;
        }
        auto it = edges_.find(f);
        if (it == edges_.end()) break;
        f = it->second.parent;
      }
    }
  }
  if (!chain_updated) return Status::Ok();
  // Compose parent <- ... <- child.
  std::vector<const Transform*> chain;
  std::string f = tf_child_;
  for (size_t hops = 0; f != tf_parent_; ++hops) {
    auto it = edges_.find(f);
    if (it == edges_.end() || hops > 64) return Status::Ok();  // chain not complete (yet)
    chain.push_back(&it->second.tf);
    f = it->second.parent;
  }
  Transform total;
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) total = Compose(total, **it);
  const auto e = ToEuler(total.q);
  if (!e) return Status::Ok();
  EgoPose pose;
  pose.t = chain_t;
  pose.x_m = total.tx;
  pose.y_m = total.ty;
  pose.heading_rad = e->yaw;
  // Several transforms of one time (one per edge of the chain): the last, complete one counts.
  return AddEgo(s, pose, true);
}

Status Converter::FixMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(CheckTime(s, t, true));
  const double lat = s->Value(0), lon = s->Value(1), alt = s->Value(2), status = s->Value(3);
  // status.status < 0: no fix.
  if (!(status >= 0) || !std::isfinite(lat) || !std::isfinite(lon)) return Status::Ok();
  fixes_.push_back({t, lat, lon, std::isfinite(alt) ? alt : 0.0});
  return Status::Ok();
}

Quat Conjugate(const Quat& q) { return {-q.x, -q.y, -q.z, q.w}; }

Quat FromRpyDeg(const double rpy_deg[3]) {
  const double r = rpy_deg[0] / kRadToDeg / 2, p = rpy_deg[1] / kRadToDeg / 2,
               y = rpy_deg[2] / kRadToDeg / 2;
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p),
               cy = std::cos(y), sy = std::sin(y);
  return {sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
          cr * cp * cy + sr * sp * sy};
}

Status Converter::ImuMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(CheckTime(s, t, true));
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

Status Converter::FinishEgoFromFix() {
  if (!imu_q_.empty()) {
    const std::string parent = StripSlash(map_.ego.imu_parent);
    const std::string child = map_.ego.imu_child.empty() ? imu_frame_ : StripSlash(map_.ego.imu_child);
    const auto m = LookupTf(parent, child);
    if (!m) {
      return InvalidInput(fmt::format("{}: topic {} (ego.imu_mount): no transform {} <- {} in "
                                      "/tf_static",
                                      rec_.path(), map_.ego.imu, parent,
                                      child.empty() ? "(no frame_id)" : child));
    }
    const Eigen::Quaterniond r(Eigen::Matrix3d(m->topLeftCorner<3, 3>()));
    const Quat mount{r.x(), r.y(), r.z(), r.w()};
    for (const auto& [t, q] : imu_q_) {
      if (const auto e = ToEuler(Mul(q, Conjugate(mount)))) imu_yaw_.emplace_back(t, e->yaw);
    }
    imu_q_.clear();
  }
  if (fixes_.empty()) {
    return InvalidInput(fmt::format("{}: topic {} (ego.fix): no message with a valid fix",
                                    rec_.path(), map_.ego.fix));
  }
  if (imu_yaw_.empty()) {
    return InvalidInput(fmt::format("{}: topic {} (ego.imu): no message with an orientation",
                                    rec_.path(), map_.ego.imu));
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
    result_.drive.ego.push_back(e);
  }
  return Status::Ok();
}

Status Converter::ObjectsMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(CheckTime(s, t, false));
  // Element layout: class, x, y, [id], [width], [length] (internal::ObjectPaths).
  const bool array = !map_.objects.array.empty();
  const size_t w = array ? s->reader.spec().element_paths.size() : 0;
  const size_t n = array ? s->out.elements : 1;
  const size_t base = array ? 0 : static_cast<size_t>(s->time_slots);
  for (size_t i = 0; i < n; ++i) {
    const double* v = array ? &s->out.element_values[i * w] : &s->out.values[base];
    const std::string_view* str = array ? &s->out.element_strings[i * w] : &s->out.strings[base];
    Detection d;
    // A non-finite position counts as missing: no detection.
    if (!internal::ObjectFromFields(map_.objects, t, v, str, &d)) continue;
    objects_.push_back(d);
  }
  return Status::Ok();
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

std::optional<Eigen::Matrix4d> Converter::LookupTf(const std::string& target,
                                                   const std::string& source) const {
  // Each frame's ancestors with ancestor_from_frame, up to the root of its tree.
  auto ancestors = [&](const std::string& frame) {
    std::vector<std::pair<std::string, Eigen::Matrix4d>> up = {{frame, Eigen::Matrix4d::Identity()}};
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

Status Converter::BoxesMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(CheckTime(s, t, false));
  const BoxCloudRole& role = map_.objects.box_cloud;
  const BoxFields& f = role.fields;
  // Element layout: class, x_min/x_center, y_min/y_center, x_max/width, y_max/height, [score].
  const bool array = !map_.objects.array.empty();
  const size_t w = array ? s->reader.spec().element_paths.size() : 0;
  const size_t n = array ? s->out.elements : 1;
  const size_t base = array ? 0 : static_cast<size_t>(s->time_slots);
  BoxScan scan{t, s->index, {}};
  for (size_t i = 0; i < n; ++i) {
    const double* v = array ? &s->out.element_values[i * w] : &s->out.values[base];
    const std::string_view* str = array ? &s->out.element_strings[i * w] : &s->out.strings[base];
    const std::string label = !str[0].empty() ? std::string(str[0])
                              : std::isfinite(v[0]) ? FormatLabel(v[0])
                                                    : std::string();
    const auto it = map_.objects.class_map.find(label);
    const std::string name = it != map_.objects.class_map.end() ? it->second : label;
    perception::Box2D b;
    b.cls = ParseObjectClass(name);
    if (b.cls == ObjectClass::kUnknown) continue;  // as `heed localise`: not a tracked class
    if (const auto size = perception::FinerVehicleSize(name)) {
      b.length_m = size->length_m;
      b.width_m = size->width_m;
    }
    if (f.centre_form()) {
      b.x1 = v[1] - 0.5 * v[3];
      b.y1 = v[2] - 0.5 * v[4];
      b.x2 = v[1] + 0.5 * v[3];
      b.y2 = v[2] + 0.5 * v[4];
    } else {
      b.x1 = v[1];
      b.y1 = v[2];
      b.x2 = v[3];
      b.y2 = v[4];
    }
    // A non-finite or empty box counts as missing.
    if (!std::isfinite(b.x1) || !std::isfinite(b.y1) || !std::isfinite(b.x2) ||
        !std::isfinite(b.y2) || !(b.x2 > b.x1) || !(b.y2 > b.y1)) {
      continue;
    }
    if (!f.score.empty()) {
      if (!std::isfinite(v[5])) continue;
      b.score = v[5];
      if (b.score < role.min_score) continue;
    }
    scan.boxes.push_back(b);
  }
  last_box_t_ = t;
  if (!scan.boxes.empty()) pending_boxes_.push_back(std::move(scan));
  return ResolveBoxes(false);
}

Status Converter::CloudMessage(Source* s, const RawMessage& m) {
  auto v = Decode(s->schema, m.data);
  if (!v) return InvalidInput(fmt::format("{}: {}", WhereMessage(*s), v.status().message()));
  const double t = MessageTime(s->schema, *v, m.log_time_ns);
  HEED_RETURN_IF_ERROR(CheckTime(s, t, true));
  auto points = PointCloudXyz(*v);
  if (!points) {
    return InvalidInput(fmt::format("{} (objects.cloud): {}", WhereMessage(*s),
                                    points.status().message()));
  }
  Cloud c{t, "", std::move(*points)};
  if (const Value* f = v->Find("header.frame_id"); f != nullptr && f->kind == Value::Kind::kString) {
    c.frame = StripSlash(f->str);
  }
  clouds_.push_back(std::move(c));
  return ResolveBoxes(false);
}

Status Converter::CameraInfoMessage(Source* s, const RawMessage& m) {
  auto v = Decode(s->schema, m.data);
  if (!v) return InvalidInput(fmt::format("{}: {}", WhereMessage(*s), v.status().message()));
  auto c = ReadCameraInfo(*v);
  if (!c) {
    return InvalidInput(fmt::format("{} (objects.camera_info): {}", WhereMessage(*s),
                                    c.status().message()));
  }
  c->frame_id = StripSlash(c->frame_id);
  camera_ = std::move(*c);
  return ResolveBoxes(false);
}

// Clouds older than this behind the newest are dropped (memory stays bounded when the boxes
// lag or stop): a box message logged later than that after its cloud finds none.
constexpr double kCloudKeepS = 2.0;

Status Converter::ResolveBoxes(bool at_end) {
  const BoxCloudRole& role = map_.objects.box_cloud;
  while (!pending_boxes_.empty()) {
    const BoxScan& b = pending_boxes_.front();
    const std::string where = fmt::format("{}: topic {} message {} (t = {:.6f})", rec_.path(),
                                          role.boxes, b.index, b.t);
    // Wait for a cloud at or after the boxes (the nearest is then known), the camera and the
    // transforms, at most kCloudKeepS of cloud time.
    const bool last_chance = at_end || (!clouds_.empty() && clouds_.back().t - b.t > kCloudKeepS);
    if (!last_chance && (clouds_.empty() || clouds_.back().t < b.t || !camera_)) break;
    if (!camera_) {
      return InvalidInput(fmt::format("{}: no CameraInfo on {} (objects.camera_info) {}", where,
                                      role.camera_info,
                                      at_end ? "before the end of the recording"
                                             : fmt::format("within {} s", kCloudKeepS)));
    }
    const Cloud* best = nullptr;
    for (const Cloud& c : clouds_) {
      if (best == nullptr || std::fabs(c.t - b.t) < std::fabs(best->t - b.t)) best = &c;
    }
    if (best == nullptr || std::fabs(best->t - b.t) > role.max_cloud_offset_s) {
      return InvalidInput(fmt::format(
          "{}: no cloud on {} (objects.cloud) within max_cloud_offset_s = {} s{}", where,
          role.cloud, role.max_cloud_offset_s,
          best == nullptr ? "" : fmt::format(" (the nearest is {:.6f} s away)", best->t - b.t)));
    }
    auto transform = [&](const LidarTransform& lt, const std::string& target_default,
                         const char* key) -> Result<Eigen::Matrix4d> {
      if (!lt.from_tf) return RowMajor(lt.matrix);
      const std::string target = lt.parent.empty() ? target_default : StripSlash(lt.parent);
      const std::string source = lt.child.empty() ? best->frame : StripSlash(lt.child);
      if (const auto m = LookupTf(target, source)) return *m;
      return InvalidInput(fmt::format("{}: no transform {} <- {} in /tf_static (objects.{}); give "
                                      "the frames or a matrix in the topic map",
                                      where, target.empty() ? "(no frame_id)" : target,
                                      source.empty() ? "(no frame_id)" : source, key));
    };
    auto cam = transform(role.lidar_to_camera, camera_->frame_id, "lidar_to_camera");
    if (!cam && !last_chance) break;  // the static transforms may come later
    if (!cam) return cam.status();
    auto veh = transform(role.lidar_to_vehicle, StripSlash(role.vehicle_frame), "lidar_to_vehicle");
    if (!veh && !last_chance) break;
    if (!veh) return veh.status();
    const std::vector<perception::CameraModel> cameras = {camera_->Camera(*cam)};
    auto res = perception::LocaliseBoxes(best->points, *veh, cameras, b.boxes, localiser_);
    if (!res) return res.status().WithContext(where);
    for (const perception::LocalisedObject& o : *res) {
      if (!o.ok) continue;
      Detection d;
      d.t = b.t;
      d.cls = o.cls;
      d.x_m = o.centre_m.x();
      d.y_m = o.centre_m.y();
      objects_.push_back(d);
    }
    pending_boxes_.pop_front();
  }
  // Keep the last cloud at or before the oldest box still to come, and the newer ones.
  const double ref = pending_boxes_.empty() ? last_box_t_ : pending_boxes_.front().t;
  while (clouds_.size() >= 2 && clouds_[1].t <= ref) clouds_.pop_front();
  while (clouds_.size() >= 2 && clouds_.front().t < clouds_.back().t - kCloudKeepS) {
    clouds_.pop_front();
  }
  return Status::Ok();
}

Status Converter::OpenBoxCloud(
    const std::function<void(std::unique_ptr<Source>,
                             std::function<Status(Source*, const RawMessage&)>)>& add,
    bool have_static_tf) {
  const BoxCloudRole& role = map_.objects.box_cloud;
  localiser_.ground_z_m = role.ground_z_m;
  if (const std::string e = localiser_.Validate(); !e.empty()) {
    return InvalidInput(fmt::format("{}: objects.ground_z_m: {}", map_.path, e));
  }
  auto b = Open("objects.boxes", role.boxes, {});
  if (!b) return b.status();
  const BoxFields& f = role.fields;
  std::vector<std::string> el = {f.cls};
  if (f.centre_form()) {
    el.insert(el.end(), {f.x_center, f.y_center, f.width, f.height});
  } else {
    el.insert(el.end(), {f.x_min, f.y_min, f.x_max, f.y_max});
  }
  if (!f.score.empty()) el.push_back(f.score);
  if (map_.objects.array.empty()) {
    HEED_RETURN_IF_ERROR(Compile(b->get(), el, "", {}, "objects.fields"));
  } else {
    HEED_RETURN_IF_ERROR(Compile(b->get(), {}, map_.objects.array, el, "objects.array/fields"));
  }
  add(std::move(*b), [this](Source* x, const RawMessage& m) { return BoxesMessage(x, m); });
  auto c = Open("objects.cloud", role.cloud, {"sensor_msgs/PointCloud2"});
  if (!c) return c.status();
  (*c)->whole = true;
  add(std::move(*c), [this](Source* x, const RawMessage& m) { return CloudMessage(x, m); });
  auto i = Open("objects.camera_info", role.camera_info, {"sensor_msgs/CameraInfo"});
  if (!i) return i.status();
  (*i)->whole = true;
  add(std::move(*i), [this](Source* x, const RawMessage& m) { return CameraInfoMessage(x, m); });
  if (have_static_tf || (!role.lidar_to_camera.from_tf && !role.lidar_to_vehicle.from_tf)) {
    return Status::Ok();
  }
  auto t = Open(role.lidar_to_camera.from_tf ? "objects.lidar_to_camera" : "objects.lidar_to_vehicle",
                "/tf_static", {"tf2_msgs/TFMessage"});
  if (!t) return t.status();
  (*t)->role = "objects static";
  HEED_RETURN_IF_ERROR(CompileTf(t->get()));
  add(std::move(*t), [this](Source* x, const RawMessage& m) { return TfMessage(x, m, true); });
  return Status::Ok();
}

Status Converter::FinishObjects() {
  const auto& ego = result_.drive.ego;
  if (map_.objects.frame == ObjectsRole::Frame::kMap) {
    if (ego.empty()) {
      return InvalidInput(fmt::format("{}: topic {} (objects, frame: map) needs the ego role to "
                                      "convert map positions to the vehicle frame",
                                      rec_.path(), map_.objects.topic));
    }
    for (Detection& d : objects_) {
      const Vec2 v_m = VehicleFromMap(InterpolateEgo(ego, d.t), {d.x_m, d.y_m});
      d.x_m = v_m.x;
      d.y_m = v_m.y;
    }
  }
  auto& out = result_.drive.objects;
  if (map_.objects.tracked) {
    out = std::move(objects_);
  } else {
    std::vector<Detection> known, unknown;
    for (const Detection& d : objects_) {
      (d.cls == ObjectClass::kUnknown ? unknown : known).push_back(d);
    }
    out = tracking::TrackDetections(known, ego, options_.tracker).states;
    // Detections of unknown class stay (counted and ignored by the method, as in a folder).
    if (!unknown.empty()) {
      out.insert(out.end(), unknown.begin(), unknown.end());
      std::stable_sort(out.begin(), out.end(),
                       [](const Detection& a, const Detection& b) { return a.t < b.t; });
    }
  }
  for (const Detection& d : out) {
    if (d.cls == ObjectClass::kUnknown) ++result_.drive.unknown_class_rows;
  }
  return Status::Ok();
}

Result<RecordingDrive> Converter::Run() {
  if (const std::string e = options_.Validate(); !e.empty()) {
    return InvalidInput("recording options: " + e);
  }
  result_.drive.source = rec_.path();
  for (const auto& w : rec_.warnings()) result_.warnings.push_back(rec_.path() + ": " + w);
  uint64_t total_messages = 0;
  for (const auto& t : rec_.topics()) total_messages += t.message_count;
  if (total_messages == 0) {
    return InvalidInput(fmt::format("{}: the recording has no messages", rec_.path()));
  }
  // Sources by topic index: (source, handler). A topic can feed one role only once.
  std::vector<std::unique_ptr<Source>> sources;
  std::vector<std::function<Status(Source*, const RawMessage&)>> handlers;
  auto add = [&](std::unique_ptr<Source> s, std::function<Status(Source*, const RawMessage&)> h) {
    sources.push_back(std::move(s));
    handlers.push_back(std::move(h));
  };
  const TopicMap& mp = map_;
  if (mp.head.named()) {
    result_.has_head = true;
    if (!mp.head.pose.empty()) {
      auto s = Open("head.pose", mp.head.pose, internal::HeadPoseTypes());
      if (!s) return s.status();
      HEED_RETURN_IF_ERROR(Compile(s->get(), internal::HeadPosePaths((*s)->type)));
      add(std::move(*s), [this](Source* x, const RawMessage& m) { return Head(x, m); });
    } else {
      auto s = Open("head.images", mp.head.images,
                    {"sensor_msgs/Image", "sensor_msgs/CompressedImage"});
      if (!s) return s.status();
      const ImageHeadFactory factory = GetImageHeadFactory();
      if (factory == nullptr) {
        return InvalidInput(fmt::format("{}: topic {} (head.images): the head-pose stage (vision "
                                        "plugin) is not loaded",
                                        rec_.path(), mp.head.images));
      }
      auto est = factory(mp.head.headpose);
      if (!est) return est.status().WithContext(mp.path + ": head.headpose");
      images_ = std::move(*est);
      (*s)->whole = true;
      add(std::move(*s), [this](Source* x, const RawMessage& m) { return Images(x, m); });
    }
  }
  if (mp.ego.named()) {
    result_.has_ego = true;
    if (!mp.ego.pose.empty() && !mp.ego.parent.empty()) {
      ego_kind_ = EgoKind::kTf;
      tf_parent_ = StripSlash(mp.ego.parent);
      tf_child_ = StripSlash(mp.ego.child);
      for (const bool is_static : {false, true}) {
        const std::string topic = is_static ? "/tf_static" : mp.ego.pose;
        if (is_static && topic == mp.ego.pose) continue;
        auto s = Open(is_static ? "ego.pose static" : "ego.pose", topic, {"tf2_msgs/TFMessage"},
                      is_static);
        if (!s) return s.status();
        if (!*s) continue;
        HEED_RETURN_IF_ERROR(CompileTf(s->get()));
        add(std::move(*s), [this, is_static](Source* x, const RawMessage& m) {
          return TfMessage(x, m, is_static);
        });
      }
    } else if (!mp.ego.pose.empty()) {
      std::vector<std::string> types = internal::EgoPoseTypes();
      types.push_back("tf2_msgs/TFMessage");  // accepted here to say what the map lacks
      auto s = Open("ego.pose", mp.ego.pose, types);
      if (!s) return s.status();
      const std::string& type = (*s)->type;
      if (type == "tf2_msgs/TFMessage") {
        return InvalidInput(fmt::format("{}: topic {} (ego.pose) is a /tf topic: the topic map "
                                        "must name its 'parent' and 'child' frames",
                                        rec_.path(), mp.ego.pose));
      }
      ego_kind_ = type == "nav_msgs/Odometry"           ? EgoKind::kOdometry
                  : type == "geometry_msgs/PoseStamped" ? EgoKind::kPose
                                                        : EgoKind::kPoseCov;
      HEED_RETURN_IF_ERROR(Compile(s->get(), internal::EgoPosePaths(type)));
      add(std::move(*s), [this](Source* x, const RawMessage& m) { return EgoPoseMessage(x, m); });
    } else {
      auto f = Open("ego.fix", mp.ego.fix, {"sensor_msgs/NavSatFix"});
      if (!f) return f.status();
      HEED_RETURN_IF_ERROR(Compile(f->get(), {"latitude", "longitude", "altitude", "status.status"}));
      add(std::move(*f), [this](Source* x, const RawMessage& m) { return FixMessage(x, m); });
      auto i = Open("ego.imu", mp.ego.imu, {"sensor_msgs/Imu"});
      if (!i) return i.status();
      std::vector<std::string> paths = {"orientation.x", "orientation.y", "orientation.z",
                                        "orientation.w"};
      const bool mount_tf = mp.ego.imu_mount == EgoRole::ImuMount::kTf;
      if (mount_tf) paths.push_back("header.frame_id");
      HEED_RETURN_IF_ERROR(Compile(i->get(), paths));
      add(std::move(*i), [this](Source* x, const RawMessage& m) { return ImuMessage(x, m); });
      if (mount_tf) {
        auto t = Open("ego.imu_mount", "/tf_static", {"tf2_msgs/TFMessage"});
        if (!t) return t.status();
        HEED_RETURN_IF_ERROR(CompileTf(t->get()));
        (*t)->role = "ego.pose static";  // /tf_static, shared with objects.boxes
        add(std::move(*t), [this](Source* x, const RawMessage& m) { return TfMessage(x, m, true); });
      }
    }
  }
  if (mp.objects.box_cloud.named()) {
    result_.has_objects = true;
    const bool have_static_tf = std::any_of(sources.begin(), sources.end(), [](const auto& s) {
      return s->role == "ego.pose static";
    });
    HEED_RETURN_IF_ERROR(OpenBoxCloud(add, have_static_tf));
  } else if (mp.objects.named()) {
    result_.has_objects = true;
    auto s = Open("objects", mp.objects.topic, {});
    if (!s) return s.status();
    const std::vector<std::string> el = internal::ObjectPaths(mp.objects);
    if (mp.objects.array.empty()) {
      HEED_RETURN_IF_ERROR(Compile(s->get(), el, "", {}, "objects.fields"));
    } else {
      HEED_RETURN_IF_ERROR(Compile(s->get(), {}, mp.objects.array, el, "objects.array/fields"));
    }
    add(std::move(*s), [this](Source* x, const RawMessage& m) { return ObjectsMessage(x, m); });
  }
  // Dispatch table by topic index.
  std::vector<int> by_topic(rec_.topics().size(), -1);
  std::vector<bool> selected(rec_.topics().size(), false);
  uint64_t total = 0;
  for (size_t i = 0; i < sources.size(); ++i) {
    const size_t t = static_cast<size_t>(sources[i]->topic);
    if (by_topic[t] >= 0) {
      return InvalidInput(fmt::format("{}: topic {} plays two roles ({} and {})", mp.path,
                                      sources[i]->topic_name,
                                      sources[static_cast<size_t>(by_topic[t])]->role,
                                      sources[i]->role));
    }
    by_topic[t] = static_cast<int>(i);
    selected[t] = true;
    total += rec_.topics()[t].message_count;
  }
  size_t done = 0;
  const size_t step = std::max<size_t>(1, static_cast<size_t>(total / 100));
  auto read = rec_.Read(selected, [&](const RawMessage& m) -> Status {
    const int si = m.topic < by_topic.size() ? by_topic[m.topic] : -1;
    if (si < 0) return Status::Ok();
    Source* s = sources[static_cast<size_t>(si)].get();
    if (!s->whole) {
      const Status st = s->reader.Read(m.data, &s->out);
      if (!st.ok()) return InvalidInput(fmt::format("{}: {}", WhereMessage(*s), st.message()));
    }
    HEED_RETURN_IF_ERROR(handlers[static_cast<size_t>(si)](s, m));
    ++s->index;
    if (options_.progress && ++done % step == 0) options_.progress(done, total);
    return Status::Ok();
  });
  if (!read) return read.status();
  result_.messages = read->messages;
  if (options_.progress) options_.progress(total, total);
  for (const auto& w : rec_.warnings()) {
    const std::string line = rec_.path() + ": " + w;
    if (std::find(result_.warnings.begin(), result_.warnings.end(), line) ==
        result_.warnings.end()) {
      result_.warnings.push_back(line);
    }
  }
  for (const auto& s : sources) {
    if (s->index == 0 && s->role != "ego.pose static" && s->role != "objects static") {
      return InvalidInput(fmt::format("{}: topic {} ({}) has no messages", rec_.path(),
                                      s->topic_name, s->role));
    }
  }
  if (images_) {
    auto h = images_->Finish();
    if (!h) return h.status().WithContext(rec_.path() + ": topic " + mp.head.images);
    result_.drive.head = std::move(*h);
  }
  if (!fixes_.empty() || !imu_yaw_.empty() || !imu_q_.empty()) {
    HEED_RETURN_IF_ERROR(FinishEgoFromFix());
  }
  if (result_.has_ego && result_.drive.ego.empty()) {
    return InvalidInput(fmt::format("{}: topic {} (ego): no pose could be read{}", rec_.path(),
                                    mp.ego.pose.empty() ? mp.ego.fix : mp.ego.pose,
                                    ego_kind_ == EgoKind::kTf
                                        ? fmt::format(" (no chain {} -> {} in the transforms)",
                                                      tf_parent_, tf_child_)
                                        : ""));
  }
  if (mp.objects.box_cloud.named()) HEED_RETURN_IF_ERROR(ResolveBoxes(true));
  if (result_.has_objects) HEED_RETURN_IF_ERROR(FinishObjects());
  return std::move(result_);
}

bool IsFinite(double v) { return std::isfinite(v); }

// Shortest round-trip text of a double; "" for a non-finite one (an empty, optional cell).
std::string Num(double v) { return IsFinite(v) ? fmt::format("{}", v) : std::string(); }

}  // namespace

void SetImageHeadFactory(ImageHeadFactory factory) { g_image_head_factory = factory; }
ImageHeadFactory GetImageHeadFactory() { return g_image_head_factory; }

std::string ToDriveOptions::Validate() const {
  for (const auto& c : tracker.classes) {
    if (std::string e = c.Validate(); !e.empty()) return "tracker: " + e;
  }
  return {};
}

Result<RecordingDrive> ToDrive(Recording& recording, const TopicMap& map,
                               const ToDriveOptions& options) {
  Converter c(recording, map, options);
  return c.Run();
}

Result<DriveMeta> ReadRecordingMeta(const std::string& path, const DriveDefaults& defaults) {
  std::error_code ec;
  fs::path p(path);
  while (p.has_filename() == false && p.has_parent_path() && p != p.root_path()) {
    p = p.parent_path();  // "run/" -> "run"
  }
  const bool folder = fs::is_directory(p, ec);
  const std::string stem = folder ? p.filename().string() : p.stem().string();
  const fs::path yaml = folder ? p / "drive.yaml" : p.parent_path() / (stem + ".yaml");
  DriveMeta meta;
  meta.drive = defaults.drive.value_or(stem);
  meta.driver = defaults.driver.value_or(meta.driver);
  if (defaults.eye_point_m) meta.eye_point_m = *defaults.eye_point_m;
  if (defaults.laps) meta.laps = *defaults.laps;
  if (!fs::exists(yaml, ec)) return meta;
  auto own = io::ReadDriveYaml(yaml.string(), stem);
  if (!own) return own.status();
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml.string());
  } catch (const YAML::Exception& e) {
    return InvalidInput(fmt::format("{}: malformed YAML: {}", yaml.string(), e.msg));
  }
  if (root["drive"].IsDefined()) meta.drive = own->drive;
  if (root["driver"].IsDefined()) meta.driver = own->driver;
  if (root["eye_point_m"].IsDefined()) meta.eye_point_m = own->eye_point_m;
  if (root["laps"].IsDefined()) meta.laps = own->laps;
  return meta;
}

Result<RecordingDrive> ReadRecordingDrive(const std::string& path, const TopicMap& map,
                                          const ToDriveOptions& options) {
  auto meta = ReadRecordingMeta(path, map.defaults);
  if (!meta) return meta.status();
  auto rec = OpenRecording(path);
  if (!rec) return rec.status();
  auto d = ToDrive(**rec, map, options);
  if (!d) return d.status();
  d->drive.meta = std::move(*meta);
  return d;
}

std::vector<std::pair<std::string, std::string>> DriveFolderFiles(const RecordingDrive& d) {
  std::vector<std::pair<std::string, std::string>> files;
  if (d.has_head) {
    std::string s = "t,yaw_deg,pitch_deg,roll_deg,confidence\n";
    s.reserve(s.size() + d.drive.head.size() * 64);
    for (const HeadSample& h : d.drive.head) {
      s += fmt::format("{},{},{},{},{}\n", h.t, Num(h.yaw_deg), Num(h.pitch_deg), Num(h.roll_deg),
                       h.confidence);
    }
    files.emplace_back("head.csv", std::move(s));
  }
  if (d.has_objects) {
    std::string s = "t,id,class,x_m,y_m,width_m,length_m\n";
    s.reserve(s.size() + d.drive.objects.size() * 64);
    for (const Detection& o : d.drive.objects) {
      s += fmt::format("{},{},{},{},{},{},{}\n", o.t, o.id, ObjectClassName(o.cls), o.x_m, o.y_m,
                       Num(o.width_m), Num(o.length_m));
    }
    files.emplace_back("objects.csv", std::move(s));
  }
  if (d.has_ego) {
    std::string s = "t,x_m,y_m,heading_rad,speed_mps\n";
    s.reserve(s.size() + d.drive.ego.size() * 64);
    for (const EgoPose& e : d.drive.ego) {
      s += fmt::format("{},{},{},{},{}\n", e.t, e.x_m, e.y_m, e.heading_rad, Num(e.speed_mps));
    }
    files.emplace_back("ego.csv", std::move(s));
  }
  const DriveMeta& m = d.drive.meta;
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "drive" << YAML::Value << m.drive << YAML::Key << "driver"
    << YAML::Value << m.driver << YAML::Key << "eye_point_m" << YAML::Value << YAML::Flow
    << YAML::BeginSeq << fmt::format("{}", m.eye_point_m.x) << fmt::format("{}", m.eye_point_m.y)
    << YAML::EndSeq;
  if (!m.laps.empty()) {
    y << YAML::Key << "laps" << YAML::Value << YAML::BeginSeq;
    for (const auto& l : m.laps) {
      y << YAML::Flow << YAML::BeginMap << YAML::Key << "lap" << YAML::Value << l.lap << YAML::Key
        << "start" << YAML::Value << fmt::format("{}", l.start) << YAML::Key << "end"
        << YAML::Value << fmt::format("{}", l.end) << YAML::EndMap;
    }
    y << YAML::EndSeq;
  }
  y << YAML::EndMap;
  files.emplace_back("drive.yaml", std::string(y.c_str()) + "\n");
  return files;
}

}  // namespace heed::ingest
