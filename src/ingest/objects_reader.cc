#include "src/ingest/objects_reader.h"

#include <fmt/format.h>

#include <algorithm>

#include "heed/tracking/track_detections.h"

namespace heed::ingest::internal {

using recording::RawMessage;

Status ObjectsReader::Open() {
  const ObjectsRole& role = map_.objects;
  if (role.box_cloud.named()) {
    // /tf_static read already for the ego's IMU mount or /tf chain: shared, not read twice.
    return box_cloud_.Open(sources_.HasRole("ego.pose static"));
  }
  auto s = sources_.Open("objects", role.topic, {});
  if (!s) return s.status();
  const std::vector<std::string> el = ObjectPaths(role);
  if (role.array.empty()) {
    HEED_RETURN_IF_ERROR(sources_.Compile(s->get(), el, "", {}, "objects.fields"));
  } else {
    HEED_RETURN_IF_ERROR(sources_.Compile(s->get(), {}, role.array, el, "objects.array/fields"));
  }
  sources_.Add(std::move(*s),
               [this](Source* x, const RawMessage& m) { return ObjectsMessage(x, m); });
  return Status::Ok();
}

Status ObjectsReader::ObjectsMessage(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, t, false));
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
    if (!ObjectFromFields(map_.objects, t, v, str, &d)) continue;
    objects_.push_back(d);
  }
  return Status::Ok();
}

Status ObjectsReader::Finish(Drive* drive) {
  const std::vector<EgoPose>& ego = drive->ego;
  if (map_.objects.box_cloud.named()) HEED_RETURN_IF_ERROR(box_cloud_.Finish());
  if (map_.objects.frame == ObjectsRole::Frame::kMap) {
    if (ego.empty()) {
      return InvalidInput(
          fmt::format("{}: topic {} (objects, frame: map) needs the ego role to "
                      "convert map positions to the vehicle frame",
                      sources_.path(), map_.objects.topic));
    }
    for (Detection& d : objects_) {
      const Vec2 v_m = VehicleFromMap(InterpolateEgo(ego, d.t), {d.x_m, d.y_m});
      d.x_m = v_m.x;
      d.y_m = v_m.y;
    }
  }
  auto& out = drive->objects;
  if (map_.objects.tracked) {
    out = std::move(objects_);
  } else {
    std::vector<Detection> known, unknown;
    for (const Detection& d : objects_) {
      (d.cls == ObjectClass::kUnknown ? unknown : known).push_back(d);
    }
    out = tracking::TrackDetections(known, ego, tracker_).states;
    // Detections of unknown class stay (counted and ignored by the method, as in a folder).
    if (!unknown.empty()) {
      out.insert(out.end(), unknown.begin(), unknown.end());
      std::stable_sort(out.begin(), out.end(),
                       [](const Detection& a, const Detection& b) { return a.t < b.t; });
    }
  }
  for (const Detection& d : out) {
    if (d.cls == ObjectClass::kUnknown) ++drive->unknown_class_rows;
  }
  return Status::Ok();
}

}  // namespace heed::ingest::internal
