#include "heed/core/drive.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>

namespace heed {

ObjectClass ParseObjectClass(std::string_view name) {
  std::string s;
  s.reserve(name.size());
  for (char c : name) {
    if (c == ' ' || c == '\t' || c == '\r') continue;
    s.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  static constexpr std::array<std::pair<std::string_view, ObjectClass>, 13> kNames = {{
      {"vehicle", ObjectClass::kVehicle},
      {"car", ObjectClass::kVehicle},
      {"van", ObjectClass::kVehicle},
      {"truck", ObjectClass::kVehicle},
      {"bus", ObjectClass::kVehicle},
      {"tram", ObjectClass::kVehicle},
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

}  // namespace heed
