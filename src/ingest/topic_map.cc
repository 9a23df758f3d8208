#include "heed/ingest/topic_map.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace heed::ingest {
namespace {

class MapParser {
 public:
  explicit MapParser(const std::string& path) : path_(path) {}

  Status Error(const YAML::Node& node, const std::string& key, const std::string& msg) const {
    if (node.IsDefined() && node.Mark().line >= 0) {
      return InvalidInput(fmt::format("{}:{}: key '{}': {}", path_, node.Mark().line + 1, key, msg));
    }
    return InvalidInput(fmt::format("{}: key '{}': {}", path_, key, msg));
  }

  // Every key of `node` must be in `allowed`.
  Status CheckKeys(const YAML::Node& node, const std::string& where,
                   std::initializer_list<const char*> allowed) const {
    if (!node.IsMap()) return Error(node, where, "must be a mapping");
    for (const auto& kv : node) {
      const std::string k = kv.first.as<std::string>();
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; })) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        return Error(kv.first, Join(where, k), "unknown key (expected one of: " + list + ")");
      }
    }
    return Status::Ok();
  }

  static std::string Join(const std::string& where, const std::string& k) {
    return where.empty() ? k : where + "." + k;
  }

  // A non-empty scalar string at node[key], or "" when absent.
  Status String(const YAML::Node& node, const std::string& where, const char* key,
                std::string* out) const {
    const YAML::Node v = node[key];
    if (!v.IsDefined() || v.IsNull()) return Status::Ok();
    if (!v.IsScalar()) return Error(v, Join(where, key), "must be a string");
    *out = v.Scalar();
    if (out->empty()) return Error(v, Join(where, key), "must not be empty");
    return Status::Ok();
  }

  Status Bool(const YAML::Node& node, const std::string& where, const char* key,
              bool* out) const {
    const YAML::Node v = node[key];
    if (!v.IsDefined() || v.IsNull()) return Status::Ok();
    bool b = false;
    if (!v.IsScalar() || !YAML::convert<bool>::decode(v, b)) {
      return Error(v, Join(where, key), fmt::format("'{}' is not true or false", v.Scalar()));
    }
    *out = b;
    return Status::Ok();
  }

  Result<double> Number(const YAML::Node& v, const std::string& key) const {
    double d = 0;
    if (!v.IsScalar() || !YAML::convert<double>::decode(v, d) || !std::isfinite(d)) {
      return Error(v, key, "must be a finite number");
    }
    return d;
  }

  Status Head(const YAML::Node& n, HeadRole* h) const {
    HEED_RETURN_IF_ERROR(CheckKeys(n, "head", {"pose", "images", "headpose"}));
    HEED_RETURN_IF_ERROR(String(n, "head", "pose", &h->pose));
    HEED_RETURN_IF_ERROR(String(n, "head", "images", &h->images));
    if (!h->pose.empty() && !h->images.empty()) {
      return Error(n, "head", "give either 'pose' or 'images', not both");
    }
    if (!h->named()) return Error(n, "head", "needs 'pose' or 'images'");
    if (const YAML::Node o = n["headpose"]; o.IsDefined() && !o.IsNull()) {
      if (h->images.empty()) return Error(o, "head.headpose", "only applies with 'images'");
      if (!o.IsMap()) return Error(o, "head.headpose", "must be a mapping");
      for (const auto& kv : o) {
        const std::string k = kv.first.as<std::string>();
        if (!kv.second.IsScalar()) return Error(kv.second, "head.headpose." + k, "must be a scalar");
        h->headpose[k] = kv.second.Scalar();
      }
    }
    return Status::Ok();
  }

  Status Ego(const YAML::Node& n, EgoRole* e) const {
    HEED_RETURN_IF_ERROR(CheckKeys(
        n, "ego", {"pose", "parent", "child", "fix", "imu", "imu_mount", "imu_mount_rpy_deg"}));
    if (const YAML::Node r = n["imu_mount_rpy_deg"]; r.IsDefined() && !r.IsNull()) {
      if (!r.IsSequence() || r.size() != 3) {
        return Error(r, "ego.imu_mount_rpy_deg", "must be [roll, pitch, yaw] in degrees");
      }
      for (size_t i = 0; i < 3; ++i) {
        auto d = Number(r[i], "ego.imu_mount_rpy_deg");
        if (!d) return d.status();
        e->imu_mount_rpy_deg[i] = *d;
      }
      e->imu_mount = EgoRole::ImuMount::kAngles;
    }
    if (const YAML::Node m = n["imu_mount"]; m.IsDefined() && !m.IsNull()) {
      if (e->imu_mount != EgoRole::ImuMount::kNone) {
        return Error(m, "ego.imu_mount", "give either 'imu_mount' or 'imu_mount_rpy_deg'");
      }
      if (m.IsMap()) {
        HEED_RETURN_IF_ERROR(CheckKeys(m, "ego.imu_mount", {"parent", "child"}));
        HEED_RETURN_IF_ERROR(String(m, "ego.imu_mount", "parent", &e->imu_parent));
        HEED_RETURN_IF_ERROR(String(m, "ego.imu_mount", "child", &e->imu_child));
      } else if (!m.IsScalar() || m.Scalar() != "tf") {
        return Error(m, "ego.imu_mount", "must be tf or {parent, child} (frames in /tf_static)");
      }
      e->imu_mount = EgoRole::ImuMount::kTf;
    }
    HEED_RETURN_IF_ERROR(String(n, "ego", "pose", &e->pose));
    HEED_RETURN_IF_ERROR(String(n, "ego", "parent", &e->parent));
    HEED_RETURN_IF_ERROR(String(n, "ego", "child", &e->child));
    HEED_RETURN_IF_ERROR(String(n, "ego", "fix", &e->fix));
    HEED_RETURN_IF_ERROR(String(n, "ego", "imu", &e->imu));
    if (!e->pose.empty() && !e->fix.empty()) {
      return Error(n, "ego", "give either 'pose' or 'fix' (+ 'imu'), not both");
    }
    if (!e->named()) return Error(n, "ego", "needs 'pose' or 'fix' + 'imu'");
    if (!e->fix.empty() && e->imu.empty()) {
      return Error(n, "ego.imu", "'fix' needs 'imu' (the heading)");
    }
    if (e->fix.empty() && !e->imu.empty()) return Error(n, "ego.imu", "only applies with 'fix'");
    if (e->fix.empty() && e->imu_mount != EgoRole::ImuMount::kNone) {
      return Error(n, "ego.imu_mount", "only applies with 'fix' + 'imu'");
    }
    if (e->parent.empty() != e->child.empty()) {
      return Error(n, e->parent.empty() ? "ego.parent" : "ego.child",
                   "a /tf pose needs both 'parent' and 'child' frames");
    }
    if (!e->parent.empty() && e->pose.empty()) {
      return Error(n, "ego.parent", "'parent'/'child' apply to a /tf 'pose' topic");
    }
    if (!e->parent.empty() && e->parent == e->child) {
      return Error(n, "ego.child", "the child frame must differ from the parent frame");
    }
    return Status::Ok();
  }

  Status OptionalNumber(const YAML::Node& n, const char* key, double* out) const {
    const YAML::Node v = n[key];
    if (!v.IsDefined() || v.IsNull()) return Status::Ok();
    auto d = Number(v, std::string("objects.") + key);
    if (!d) return d.status();
    *out = *d;
    return Status::Ok();
  }

  // `tf`, {parent: P, child: C} (frames in /tf_static) or 16 numbers (row-major 4x4).
  Status Transform(const YAML::Node& n, const char* key, LidarTransform* t) const {
    const YAML::Node v = n[key];
    const std::string k = std::string("objects.") + key;
    if (!v.IsDefined() || v.IsNull()) return Status::Ok();
    if (v.IsScalar()) {
      if (v.Scalar() != "tf") return Error(v, k, "must be tf, {parent, child} or 16 numbers");
      return Status::Ok();
    }
    if (v.IsMap()) {
      HEED_RETURN_IF_ERROR(CheckKeys(v, k, {"parent", "child"}));
      HEED_RETURN_IF_ERROR(String(v, k, "parent", &t->parent));
      return String(v, k, "child", &t->child);
    }
    if (!v.IsSequence() || v.size() != 16) {
      return Error(v, k, "a matrix must be 16 numbers (4x4, row major, target_from_lidar)");
    }
    for (size_t i = 0; i < 16; ++i) {
      auto d = Number(v[i], fmt::format("{}[{}]", k, i));
      if (!d) return d.status();
      t->matrix[i] = *d;
    }
    const auto& m = t->matrix;
    if (m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1) {
      return Error(v, k, "the last row of the matrix must be 0 0 0 1");
    }
    t->from_tf = false;
    return Status::Ok();
  }

  Status BoxCloud(const YAML::Node& n, ObjectsRole* o) const {
    BoxCloudRole& b = o->box_cloud;
    HEED_RETURN_IF_ERROR(String(n, "objects", "boxes", &b.boxes));
    HEED_RETURN_IF_ERROR(String(n, "objects", "cloud", &b.cloud));
    HEED_RETURN_IF_ERROR(String(n, "objects", "camera_info", &b.camera_info));
    HEED_RETURN_IF_ERROR(String(n, "objects", "vehicle_frame", &b.vehicle_frame));
    if (!o->topic.empty()) return Error(n, "objects.topic", "give either 'topic' or 'boxes'");
    if (b.cloud.empty()) return Error(n, "objects.cloud", "missing (the PointCloud2 topic)");
    if (b.camera_info.empty()) {
      return Error(n, "objects.camera_info", "missing (the CameraInfo topic)");
    }
    if (n["frame"].IsDefined()) return Error(n["frame"], "objects.frame", "not with 'boxes'");
    HEED_RETURN_IF_ERROR(Transform(n, "lidar_to_camera", &b.lidar_to_camera));
    HEED_RETURN_IF_ERROR(Transform(n, "lidar_to_vehicle", &b.lidar_to_vehicle));
    HEED_RETURN_IF_ERROR(OptionalNumber(n, "max_cloud_offset_s", &b.max_cloud_offset_s));
    if (!(b.max_cloud_offset_s >= 0)) {
      return Error(n["max_cloud_offset_s"], "objects.max_cloud_offset_s", "must be >= 0");
    }
    HEED_RETURN_IF_ERROR(OptionalNumber(n, "ground_z_m", &b.ground_z_m));
    HEED_RETURN_IF_ERROR(OptionalNumber(n, "min_score", &b.min_score));
    const YAML::Node f = n["fields"];
    if (!f.IsDefined() || f.IsNull()) return Error(n, "objects.fields", "missing");
    const char* where = "objects.fields";
    HEED_RETURN_IF_ERROR(CheckKeys(f, where, {"class", "score", "x_min", "y_min", "x_max", "y_max",
                                              "x_center", "y_center", "width", "height"}));
    BoxFields& bf = b.fields;
    for (const auto& [k, v] :
         {std::pair{"class", &bf.cls}, std::pair{"score", &bf.score}, std::pair{"x_min", &bf.x_min},
          std::pair{"y_min", &bf.y_min}, std::pair{"x_max", &bf.x_max},
          std::pair{"y_max", &bf.y_max}, std::pair{"x_center", &bf.x_center},
          std::pair{"y_center", &bf.y_center}, std::pair{"width", &bf.width},
          std::pair{"height", &bf.height}}) {
      HEED_RETURN_IF_ERROR(String(f, where, k, v));
    }
    if (bf.cls.empty()) return Error(f, "objects.fields.class", "missing");
    const bool corners = !bf.x_min.empty() || !bf.y_min.empty() || !bf.x_max.empty() ||
                         !bf.y_max.empty();
    const bool centre = !bf.x_center.empty() || !bf.y_center.empty() || !bf.width.empty() ||
                        !bf.height.empty();
    if (corners == centre) {
      return Error(f, where, "give the box as x_min, y_min, x_max, y_max or as x_center, "
                             "y_center, width, height");
    }
    const std::vector<std::pair<const char*, const std::string*>> need =
        corners ? std::vector<std::pair<const char*, const std::string*>>{
                      {"x_min", &bf.x_min}, {"y_min", &bf.y_min}, {"x_max", &bf.x_max},
                      {"y_max", &bf.y_max}}
                : std::vector<std::pair<const char*, const std::string*>>{
                      {"x_center", &bf.x_center}, {"y_center", &bf.y_center},
                      {"width", &bf.width}, {"height", &bf.height}};
    for (const auto& [k, v] : need) {
      if (v->empty()) return Error(f, std::string("objects.fields.") + k, "missing");
    }
    o->tracked = false;
    if (const YAML::Node t = n["tracked"]; t.IsDefined() && !t.IsNull()) {
      bool tracked = false;
      HEED_RETURN_IF_ERROR(Bool(n, "objects", "tracked", &tracked));
      if (tracked) return Error(t, "objects.tracked", "boxes are detections: must be false");
    }
    return Status::Ok();
  }

  Status ClassMap(const YAML::Node& n, ObjectsRole* o) const {
    if (const YAML::Node c = n["class_map"]; c.IsDefined() && !c.IsNull()) {
      if (!c.IsMap()) return Error(c, "objects.class_map", "must be a mapping");
      for (const auto& kv : c) {
        const std::string k = kv.first.Scalar();
        if (!kv.second.IsScalar()) return Error(kv.second, "objects.class_map." + k, "not a name");
        const std::string name = kv.second.Scalar();
        if (ParseObjectClass(name) == ObjectClass::kUnknown && name != "unknown") {
          return Error(kv.second, "objects.class_map." + k,
                       fmt::format("'{}' is not a class (vehicle, pedestrian, cyclist, an alias "
                                   "of docs/method.md M2, or unknown)",
                                   name));
        }
        o->class_map[k] = name;
      }
    }
    return Status::Ok();
  }

  Status Objects(const YAML::Node& n, ObjectsRole* o) const {
    HEED_RETURN_IF_ERROR(CheckKeys(
        n, "objects",
        {"topic", "array", "fields", "class_map", "frame", "tracked", "boxes", "cloud",
         "camera_info", "lidar_to_camera", "lidar_to_vehicle", "vehicle_frame",
         "max_cloud_offset_s", "ground_z_m", "min_score"}));
    HEED_RETURN_IF_ERROR(String(n, "objects", "topic", &o->topic));
    HEED_RETURN_IF_ERROR(String(n, "objects", "array", &o->array));
    HEED_RETURN_IF_ERROR(ClassMap(n, o));
    if (const YAML::Node b = n["boxes"]; b.IsDefined() && !b.IsNull()) return BoxCloud(n, o);
    for (const char* k : {"cloud", "camera_info", "lidar_to_camera", "lidar_to_vehicle",
                          "vehicle_frame", "max_cloud_offset_s", "ground_z_m", "min_score"}) {
      if (n[k].IsDefined()) return Error(n[k], std::string("objects.") + k, "only with 'boxes'");
    }
    if (o->topic.empty()) return Error(n, "objects.topic", "missing");
    const YAML::Node f = n["fields"];
    if (!f.IsDefined() || f.IsNull()) return Error(n, "objects.fields", "missing");
    HEED_RETURN_IF_ERROR(
        CheckKeys(f, "objects.fields", {"id", "class", "x", "y", "width", "length"}));
    HEED_RETURN_IF_ERROR(String(f, "objects.fields", "id", &o->fields.id));
    HEED_RETURN_IF_ERROR(String(f, "objects.fields", "class", &o->fields.cls));
    HEED_RETURN_IF_ERROR(String(f, "objects.fields", "x", &o->fields.x));
    HEED_RETURN_IF_ERROR(String(f, "objects.fields", "y", &o->fields.y));
    HEED_RETURN_IF_ERROR(String(f, "objects.fields", "width", &o->fields.width));
    HEED_RETURN_IF_ERROR(String(f, "objects.fields", "length", &o->fields.length));
    for (const auto& [k, v] : {std::pair{"class", &o->fields.cls}, std::pair{"x", &o->fields.x},
                               std::pair{"y", &o->fields.y}}) {
      if (v->empty()) return Error(f, std::string("objects.fields.") + k, "missing");
    }
    std::string frame;
    HEED_RETURN_IF_ERROR(String(n, "objects", "frame", &frame));
    if (frame == "map") {
      o->frame = ObjectsRole::Frame::kMap;
    } else if (!frame.empty() && frame != "vehicle") {
      return Error(n["frame"], "objects.frame", fmt::format("'{}' is not vehicle or map", frame));
    }
    return Bool(n, "objects", "tracked", &o->tracked);
  }

  Status Defaults(const YAML::Node& n, DriveDefaults* d) const {
    HEED_RETURN_IF_ERROR(CheckKeys(n, "defaults", {"drive", "driver", "eye_point_m", "laps"}));
    std::string s;
    HEED_RETURN_IF_ERROR(String(n, "defaults", "drive", &s));
    if (!s.empty()) d->drive = s;
    s.clear();
    HEED_RETURN_IF_ERROR(String(n, "defaults", "driver", &s));
    if (!s.empty()) d->driver = s;
    if (const YAML::Node e = n["eye_point_m"]; e.IsDefined() && !e.IsNull()) {
      if (!e.IsSequence() || e.size() != 2) {
        return Error(e, "defaults.eye_point_m", "must be [x, y]");
      }
      auto x = Number(e[0], "defaults.eye_point_m");
      if (!x) return x.status();
      auto y = Number(e[1], "defaults.eye_point_m");
      if (!y) return y.status();
      d->eye_point_m = Vec2{*x, *y};
    }
    if (const YAML::Node l = n["laps"]; l.IsDefined() && !l.IsNull()) {
      if (!l.IsSequence()) return Error(l, "defaults.laps", "must be a list");
      std::vector<LapInterval> laps;
      std::set<int> seen;
      for (size_t i = 0; i < l.size(); ++i) {
        const std::string key = fmt::format("defaults.laps[{}]", i);
        const YAML::Node li = l[i];
        if (!li.IsMap()) return Error(li, key, "must be {lap, start, end}");
        for (const char* k : {"lap", "start", "end"}) {
          if (!li[k].IsDefined()) return Error(li, key, fmt::format("missing '{}'", k));
        }
        LapInterval lap;
        int num = 0;
        if (!YAML::convert<int>::decode(li["lap"], num) || num < 1) {
          return Error(li["lap"], key + ".lap", "must be an integer >= 1");
        }
        if (!seen.insert(num).second) return Error(li["lap"], key + ".lap", "listed twice");
        lap.lap = num;
        auto st = Number(li["start"], key + ".start");
        if (!st) return st.status();
        auto en = Number(li["end"], key + ".end");
        if (!en) return en.status();
        if (!(*st < *en)) return Error(li, key, "start must be before end");
        lap.start = *st;
        lap.end = *en;
        laps.push_back(lap);
      }
      std::sort(laps.begin(), laps.end(),
                [](const LapInterval& a, const LapInterval& b) { return a.start < b.start; });
      for (size_t i = 1; i < laps.size(); ++i) {
        if (laps[i].start < laps[i - 1].end) {
          return Error(l, "defaults.laps",
                       fmt::format("lap {} overlaps lap {}", laps[i].lap, laps[i - 1].lap));
        }
      }
      d->laps = std::move(laps);
    }
    return Status::Ok();
  }

 private:
  std::string path_;
};

}  // namespace

Result<TopicMap> ParseTopicMap(const std::string& yaml_text, const std::string& path,
                               const ConfigFileOptions& options) {
  HEED_RETURN_IF_ERROR(
      CheckConfigSize(path, "topic map", yaml_text.size(), ConfigSyntax::kYaml, options));
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    return InvalidInput(fmt::format("{}:{}: malformed YAML: {}", path, e.mark.line + 1, e.msg));
  }
  if (!root.IsMap()) return InvalidInput(fmt::format("{}: top level must be a mapping", path));
  const MapParser p(path);
  TopicMap m;
  m.path = path;
  try {
    HEED_RETURN_IF_ERROR(p.CheckKeys(root, "", {"head", "ego", "objects", "defaults"}));
    if (const YAML::Node n = root["head"]; n.IsDefined() && !n.IsNull()) {
      HEED_RETURN_IF_ERROR(p.Head(n, &m.head));
    }
    if (const YAML::Node n = root["ego"]; n.IsDefined() && !n.IsNull()) {
      HEED_RETURN_IF_ERROR(p.Ego(n, &m.ego));
    }
    if (const YAML::Node n = root["objects"]; n.IsDefined() && !n.IsNull()) {
      HEED_RETURN_IF_ERROR(p.Objects(n, &m.objects));
    }
    if (const YAML::Node n = root["defaults"]; n.IsDefined() && !n.IsNull()) {
      HEED_RETURN_IF_ERROR(p.Defaults(n, &m.defaults));
    }
  } catch (const YAML::Exception& e) {
    return InvalidInput(fmt::format("{}:{}: {}", path, e.mark.line + 1, e.msg));
  }
  if (!m.head.named() && !m.ego.named() && !m.objects.named()) {
    return InvalidInput(fmt::format("{}: names no role (head, ego, objects)", path));
  }
  return m;
}

Result<TopicMap> ReadTopicMap(const std::string& path, const ConfigFileOptions& options) {
  auto text = ReadConfigFile(path, "topic map", ConfigSyntax::kYaml, options);
  if (!text) return text.status();
  return ParseTopicMap(*text, path, options);
}

}  // namespace heed::ingest
