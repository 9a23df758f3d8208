#include "heed/ingest/live_roles.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "heed/recording/message.h"
#include "src/ingest/roles_internal.h"

namespace heed::ingest {

using recording::FieldReader;
using recording::MessageSchema;
using recording::ParseSchema;
using recording::WireFormat;

const char* LiveRoleName(LiveRole r) {
  switch (r) {
    case LiveRole::kHead:
      return "head.pose";
    case LiveRole::kEgo:
      return "ego.pose";
    case LiveRole::kObjects:
      return "objects";
  }
  return "?";
}

// The compiled reader of one topic for the (type, definition) its publisher announced last.
struct LiveRoles::Reader {
  std::string type, definition;  // what the reader was compiled for ("" = not yet)
  Status error;                  // the (type, definition) cannot be read: its error, kept
  MessageSchema schema;
  FieldReader reader;
  FieldReader::Output out;
  int time_slots = 0;
  bool odometry = false;

  double Value(size_t i) const { return out.values[static_cast<size_t>(time_slots) + i]; }
  double Time(double receipt_s) const {
    double t = time_slots == 2 ? internal::SecNsec(out.values[0], out.values[1]) : 0.0;
    if (!std::isfinite(t) || t == 0.0) t = receipt_s;
    return t;
  }
};

Result<LiveRoles> LiveRoles::Create(const TopicMap& map) {
  auto unsupported = [&](const std::string& key, const std::string& why) {
    return InvalidInput(
        fmt::format("{}: key '{}': {} (heed monitor --ros follows head.pose, ego.pose as "
                    "odometry or a pose, and tracked objects)",
                    map.path, key, why));
  };
  if (!map.head.named()) return unsupported("head", "the live monitor needs the head pose");
  if (map.head.pose.empty()) {
    return unsupported("head.images", "driver-camera images are not followed live");
  }
  if (!map.ego.fix.empty()) return unsupported("ego.fix", "GNSS fixes are not followed live");
  if (!map.ego.parent.empty()) return unsupported("ego.parent", "/tf is not followed live");
  if (map.objects.named() && !map.objects.tracked) {
    return unsupported("objects.tracked", "untracked detections are not followed live");
  }
  if (map.objects.named() && map.objects.frame == ObjectsRole::Frame::kMap && !map.ego.named()) {
    return unsupported("objects.frame", "objects in the map frame need the ego role");
  }
  LiveRoles r;
  r.topics_.push_back({map.head.pose, LiveRole::kHead});
  if (map.ego.named()) r.topics_.push_back({map.ego.pose, LiveRole::kEgo});
  if (map.objects.named()) r.topics_.push_back({map.objects.topic, LiveRole::kObjects});
  for (size_t i = 0; i < r.topics_.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (r.topics_[i].topic == r.topics_[j].topic) {
        return InvalidInput(fmt::format("{}: topic {} plays two roles ({} and {})", map.path,
                                        r.topics_[i].topic, LiveRoleName(r.topics_[j].role),
                                        LiveRoleName(r.topics_[i].role)));
      }
    }
    r.readers_.push_back(std::make_shared<Reader>());
  }
  r.objects_ = map.objects;
  return r;
}

Status LiveRoles::Decode(size_t index, const std::string& type, const std::string& definition,
                         std::span<const uint8_t> data, double receipt_s, LiveInput* out) {
  out->type = LiveInput::Type::kNone;
  const TopicRole& tr = topics_[index];
  Reader& rd = *readers_[index];
  auto where = [&] { return fmt::format("topic {} ({}, {})", tr.topic, LiveRoleName(tr.role), type); };
  if (rd.type != type || rd.definition != definition) {
    rd.type = type;
    rd.definition = definition;
    rd.error = Status::Ok();
    const std::string base = internal::BaseType(type);
    std::vector<std::string> accepted;
    std::vector<std::string> paths;
    std::string array;
    std::vector<std::string> element_paths;
    switch (tr.role) {
      case LiveRole::kHead:
        accepted = internal::HeadPoseTypes();
        paths = internal::HeadPosePaths(base);
        break;
      case LiveRole::kEgo:
        accepted = internal::EgoPoseTypes();
        paths = internal::EgoPosePaths(base);
        rd.odometry = base == "nav_msgs/Odometry";
        break;
      case LiveRole::kObjects:
        if (objects_.array.empty()) {
          paths = internal::ObjectPaths(objects_);
        } else {
          array = objects_.array;
          element_paths = internal::ObjectPaths(objects_);
        }
        break;
    }
    if (!accepted.empty() && std::find(accepted.begin(), accepted.end(), base) == accepted.end()) {
      std::string list;
      for (const auto& t : accepted) list += (list.empty() ? "" : " or ") + t;
      rd.error = InvalidInput(
          fmt::format("{}: type {} cannot play this role (expected {})", where(), type, list));
    } else if (auto schema = ParseSchema(type, definition, WireFormat::kRos1); !schema) {
      rd.error = InvalidInput(fmt::format("{}: message definition: {}", where(),
                                          schema.status().message()));
    } else {
      rd.schema = std::move(*schema);
      FieldReader::Spec spec;
      rd.time_slots = 0;
      if (rd.schema.root().has_header) {
        spec.paths = {"header.stamp.sec", "header.stamp.nsec"};
        rd.time_slots = 2;
      }
      spec.paths.insert(spec.paths.end(), paths.begin(), paths.end());
      spec.array_path = array;
      spec.element_paths = element_paths;
      auto reader = FieldReader::Compile(rd.schema, spec);
      if (!reader) {
        rd.error = InvalidInput(fmt::format("{}: {}", where(), reader.status().message()));
      } else {
        rd.reader = std::move(*reader);
      }
    }
  }
  if (!rd.error.ok()) return rd.error;
  if (const Status st = rd.reader.Read(data, &rd.out); !st.ok()) {
    return InvalidInput(fmt::format("{}: {}", where(), st.message()));
  }
  const double t = rd.Time(receipt_s);
  out->t = t;
  switch (tr.role) {
    case LiveRole::kHead:
      out->type = LiveInput::Type::kHead;
      out->head = internal::HeadFromQuat(t, {rd.Value(0), rd.Value(1), rd.Value(2), rd.Value(3)});
      break;
    case LiveRole::kEgo: {
      EgoPose e;
      e.t = t;
      e.x_m = rd.Value(0);
      e.y_m = rd.Value(1);
      const auto q = ToEuler({rd.Value(2), rd.Value(3), rd.Value(4), rd.Value(5)});
      // A non-finite mapped number counts as missing: no pose at this time.
      if (!std::isfinite(e.x_m) || !std::isfinite(e.y_m) || !q) break;
      e.heading_rad = q->yaw;
      if (rd.odometry && std::isfinite(rd.Value(6))) e.speed_mps = rd.Value(6);
      out->type = LiveInput::Type::kEgo;
      out->ego = e;
      ego_ = e;
      have_ego_ = true;
      break;
    }
    case LiveRole::kObjects: {
      out->type = LiveInput::Type::kStep;
      out->step.clear();
      const bool is_array = !objects_.array.empty();
      const size_t w = is_array ? rd.reader.spec().element_paths.size() : 0;
      const size_t n = is_array ? rd.out.elements : 1;
      const size_t base = is_array ? 0 : static_cast<size_t>(rd.time_slots);
      const bool to_vehicle = objects_.frame == ObjectsRole::Frame::kMap;
      if (to_vehicle && !have_ego_) break;  // no ego pose yet: the step cannot be placed
      for (size_t i = 0; i < n; ++i) {
        const double* v = is_array ? &rd.out.element_values[i * w] : &rd.out.values[base];
        const std::string_view* str =
            is_array ? &rd.out.element_strings[i * w] : &rd.out.strings[base];
        Detection d;
        if (!internal::ObjectFromFields(objects_, t, v, str, &d)) continue;
        if (to_vehicle) {
          const Vec2 v_m = VehicleFromMap(ego_, {d.x_m, d.y_m});
          d.x_m = v_m.x;
          d.y_m = v_m.y;
        }
        out->step.push_back(d);
      }
      break;
    }
  }
  return Status::Ok();
}

}  // namespace heed::ingest
