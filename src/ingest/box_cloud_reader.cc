#include "src/ingest/box_cloud_reader.h"

#include <fmt/format.h>

#include <cmath>

namespace heed::ingest::internal {

using recording::RawMessage;
using recording::Value;

Status BoxCloudReader::Open(bool have_static_tf) {
  const BoxCloudRole& role = map_.objects.box_cloud;
  localiser_.ground_z_m = role.ground_z_m;
  if (const std::string e = localiser_.Validate(); !e.empty()) {
    return InvalidInput(fmt::format("{}: objects.ground_z_m: {}", map_.path, e));
  }
  auto b = sources_.Open("objects.boxes", role.boxes, {});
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
    HEED_RETURN_IF_ERROR(sources_.Compile(b->get(), el, "", {}, "objects.fields"));
  } else {
    HEED_RETURN_IF_ERROR(
        sources_.Compile(b->get(), {}, map_.objects.array, el, "objects.array/fields"));
  }
  sources_.Add(std::move(*b),
               [this](Source* x, const RawMessage& m) { return BoxesMessage(x, m); });
  auto c = sources_.Open("objects.cloud", role.cloud, {"sensor_msgs/PointCloud2"});
  if (!c) return c.status();
  (*c)->whole = true;
  sources_.Add(std::move(*c),
               [this](Source* x, const RawMessage& m) { return CloudMessage(x, m); });
  auto i = sources_.Open("objects.camera_info", role.camera_info, {"sensor_msgs/CameraInfo"});
  if (!i) return i.status();
  (*i)->whole = true;
  sources_.Add(std::move(*i),
               [this](Source* x, const RawMessage& m) { return CameraInfoMessage(x, m); });
  if (have_static_tf || (!role.lidar_to_camera.from_tf && !role.lidar_to_vehicle.from_tf)) {
    return Status::Ok();
  }
  auto t = sources_.Open(
      role.lidar_to_camera.from_tf ? "objects.lidar_to_camera" : "objects.lidar_to_vehicle",
      "/tf_static", {"tf2_msgs/TFMessage"});
  if (!t) return t.status();
  (*t)->role = "objects static";
  HEED_RETURN_IF_ERROR(sources_.CompileTf(t->get()));
  sources_.Add(std::move(*t), [this](Source* x, const RawMessage& m) {
    ReadTfMessage(*x, m, &tf_);
    return Status::Ok();
  });
  return Status::Ok();
}

Status BoxCloudReader::BoxesMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, t, false));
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
    const std::string label = !str[0].empty()       ? std::string(str[0])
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

Status BoxCloudReader::CloudMessage(Source* s, const RawMessage& m) {
  auto v = recording::Decode(s->schema, m.data);
  if (!v) {
    return InvalidInput(fmt::format("{}: {}", sources_.WhereMessage(*s), v.status().message()));
  }
  const double t = recording::MessageTime(s->schema, *v, m.log_time_ns);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, t, true));
  auto points = PointCloudXyz(*v);
  if (!points) {
    return InvalidInput(fmt::format("{} (objects.cloud): {}", sources_.WhereMessage(*s),
                                    points.status().message()));
  }
  Cloud c{t, "", std::move(*points)};
  if (const Value* f = v->Find("header.frame_id");
      f != nullptr && f->kind == Value::Kind::kString) {
    c.frame = StripSlash(f->str);
  }
  clouds_.push_back(std::move(c));
  return ResolveBoxes(false);
}

Status BoxCloudReader::CameraInfoMessage(Source* s, const RawMessage& m) {
  auto v = recording::Decode(s->schema, m.data);
  if (!v) {
    return InvalidInput(fmt::format("{}: {}", sources_.WhereMessage(*s), v.status().message()));
  }
  auto c = ReadCameraInfo(*v);
  if (!c) {
    return InvalidInput(fmt::format("{} (objects.camera_info): {}", sources_.WhereMessage(*s),
                                    c.status().message()));
  }
  c->frame_id = StripSlash(c->frame_id);
  camera_ = std::move(*c);
  return ResolveBoxes(false);
}

// Clouds older than this behind the newest are dropped (memory stays bounded when the boxes
// lag or stop): a box message logged later than that after its cloud finds none.
constexpr double kCloudKeepS = 2.0;

Status BoxCloudReader::ResolveBoxes(bool at_end) {
  const BoxCloudRole& role = map_.objects.box_cloud;
  while (!pending_boxes_.empty()) {
    const BoxScan& b = pending_boxes_.front();
    const std::string where = fmt::format("{}: topic {} message {} (t = {:.6f})", sources_.path(),
                                          role.boxes, b.index, b.t);
    // Wait for a cloud at or after the boxes (the nearest is then known), the camera and the
    // transforms, at most kCloudKeepS of cloud time.
    const bool last_chance = at_end || (!clouds_.empty() && clouds_.back().t - b.t > kCloudKeepS);
    if (!last_chance && (clouds_.empty() || clouds_.back().t < b.t || !camera_)) break;
    if (!camera_) {
      return InvalidInput(fmt::format(
          "{}: no CameraInfo on {} (objects.camera_info) {}", where, role.camera_info,
          at_end ? "before the end of the recording" : fmt::format("within {} s", kCloudKeepS)));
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
      if (const auto m = tf_.Lookup(target, source)) return *m;
      return InvalidInput(
          fmt::format("{}: no transform {} <- {} in /tf_static (objects.{}); give "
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
      detections_.push_back(d);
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

}  // namespace heed::ingest::internal
