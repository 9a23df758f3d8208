#include "heed/core/drive.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>

#include "heed/core/angles.h"

namespace heed {

ObjectClass ParseObjectClass(std::string_view name) {
  std::string s;
  s.reserve(name.size());
  for (char c : name) {
    if (c == ' ' || c == '\t' || c == '\r') continue;
    s.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  static constexpr std::array<std::pair<std::string_view, ObjectClass>, 15> kNames = {{
      {"vehicle", ObjectClass::kVehicle},
      {"car", ObjectClass::kVehicle},
      {"van", ObjectClass::kVehicle},
      {"truck", ObjectClass::kVehicle},
      {"bus", ObjectClass::kVehicle},
      {"tram", ObjectClass::kVehicle},
      {"motorcycle", ObjectClass::kVehicle},  // COCO's, as perception::CocoToObjectClass
      {"motorbike", ObjectClass::kVehicle},
      {"pedestrian", ObjectClass::kPedestrian},
      {"person", ObjectClass::kPedestrian},
      {"person_sitting", ObjectClass::kPedestrian},
      {"cyclist", ObjectClass::kCyclist},
      {"bicycle", ObjectClass::kCyclist},
      {"bike", ObjectClass::kCyclist},
      {"unknown", ObjectClass::kUnknown},
  }};
  for (const auto& [n, c] : kNames) {
    if (s == n) return c;
  }
  return ObjectClass::kUnknown;
}

const char* ObjectClassName(ObjectClass c) {
  switch (c) {
    case ObjectClass::kVehicle:
      return "vehicle";
    case ObjectClass::kPedestrian:
      return "pedestrian";
    case ObjectClass::kCyclist:
      return "cyclist";
    case ObjectClass::kUnknown:
      break;
  }
  return "unknown";
}

bool PointInSite(const Site& site, Vec2 p) {
  if (!site.bounds.Contains(p, 1e-9)) return false;
  // Even-odd over all rings (holes included); a point on any ring's boundary is inside.
  bool inside = false;
  for (const Polygon& ring : site.rings) {
    if (EvenOddCrossing(ring, p)) inside = !inside;
  }
  if (inside) return true;
  // Only points the crossing test puts outside need the (slower) boundary check.
  for (const Polygon& ring : site.rings) {
    if (OnPolygonBoundary(ring, p)) return true;
  }
  return false;
}

Vec2 VehicleFromMap(const EgoPose& pose, Vec2 map_point) {
  const double c = std::cos(pose.heading_rad), s = std::sin(pose.heading_rad);
  const double dx = map_point.x - pose.x_m, dy = map_point.y - pose.y_m;
  return {c * dx + s * dy, -s * dx + c * dy};
}

Vec2 MapFromVehicle(const EgoPose& pose, Vec2 vehicle_point) {
  const double c = std::cos(pose.heading_rad), s = std::sin(pose.heading_rad);
  return {pose.x_m + c * vehicle_point.x - s * vehicle_point.y,
          pose.y_m + s * vehicle_point.x + c * vehicle_point.y};
}

EgoPose InterpolateEgo(const std::vector<EgoPose>& ego, double t) {
  if (ego.empty()) return {};
  if (t <= ego.front().t) return ego.front();
  if (t >= ego.back().t) return ego.back();
  const auto it = std::lower_bound(ego.begin(), ego.end(), t,
                                   [](const EgoPose& e, double v) { return e.t < v; });
  const EgoPose& b = *it;
  const EgoPose& a = *(it - 1);
  const double u = (t - a.t) / (b.t - a.t);
  EgoPose p = a;
  p.t = t;
  p.x_m = a.x_m + u * (b.x_m - a.x_m);
  p.y_m = a.y_m + u * (b.y_m - a.y_m);
  p.heading_rad = a.heading_rad + u * AngleDiffRad(b.heading_rad, a.heading_rad);
  return p;
}

}  // namespace heed
