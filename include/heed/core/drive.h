// In-memory form of one drive (docs/method.md M2), independent of where it came from.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/geometry.h"

namespace heed {

enum class ObjectClass : uint8_t { kVehicle = 0, kPedestrian = 1, kCyclist = 2, kUnknown = 3 };

// docs/method.md M2 class names and aliases, case-insensitive; anything else is kUnknown.
ObjectClass ParseObjectClass(std::string_view name);
const char* ObjectClassName(ObjectClass c);

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct HeadSample {
  double t = 0.0;
  double yaw_deg = kNaN;  // vehicle frame, left positive; NaN when no estimate
  double pitch_deg = kNaN;
  double roll_deg = kNaN;
  double confidence = 1.0;
};

struct Detection {
  double t = 0.0;
  ObjectClass cls = ObjectClass::kUnknown;
  double x_m = 0.0;  // vehicle frame, centre of the object
  double y_m = 0.0;
  int64_t id = -1;
  double width_m = kNaN;
  double length_m = kNaN;
};

struct EgoPose {
  double t = 0.0;
  double x_m = 0.0;  // map frame
  double y_m = 0.0;
  double heading_rad = 0.0;
  double speed_mps = kNaN;
};

// Ego pose at t: position and heading (shortest way round) interpolated linearly, clamped to
// the first and last pose outside their time range. `ego` sorted by time.
EgoPose InterpolateEgo(const std::vector<EgoPose>& ego, double t);

// A map-frame point in the vehicle frame of `pose` (x ahead, y left).
Vec2 VehicleFromMap(const EgoPose& pose, Vec2 map_point);
// A vehicle-frame point of `pose` in the map frame (the inverse of VehicleFromMap).
Vec2 MapFromVehicle(const EgoPose& pose, Vec2 vehicle_point);

struct LapInterval {
  int lap = 1;
  double start = -std::numeric_limits<double>::infinity();  // [start, end)
  double end = std::numeric_limits<double>::infinity();
};

struct DriveMeta {
  std::string drive;  // default: folder name
  std::string driver = "unknown";
  Vec2 eye_point_m;               // driver's eye in the vehicle frame
  std::vector<LapInterval> laps;  // sorted by start; empty = whole drive is lap 1
};

struct Drive {
  std::string source;  // folder path, for messages
  DriveMeta meta;
  std::vector<HeadSample> head;    // strictly increasing t
  std::vector<Detection> objects;  // non-decreasing t
  std::vector<EgoPose> ego;        // strictly increasing t
  size_t unknown_class_rows = 0;   // objects.csv rows whose class maps to kUnknown
};

// A named site polygon in the map frame; rings[0] is the outer ring, others are holes
// (all rings take part in the even-odd rule).
struct Site {
  std::string name;
  std::vector<Polygon> rings;
  Box2 bounds;
};

bool PointInSite(const Site& site, Vec2 p);

}  // namespace heed
