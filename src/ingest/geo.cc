#include "heed/ingest/geo.h"

#include <cmath>
#include <numbers>

namespace heed::ingest {
namespace {
constexpr double kA = 6378137.0;             // WGS84 semi-major axis
constexpr double kF = 1.0 / 298.257223563;   // flattening
constexpr double kE2 = kF * (2.0 - kF);      // first eccentricity squared
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

Ecef GeodeticToEcef(double lat_deg, double lon_deg, double alt_m) {
  const double lat = lat_deg * kDeg, lon = lon_deg * kDeg;
  const double s = std::sin(lat), c = std::cos(lat);
  const double n = kA / std::sqrt(1.0 - kE2 * s * s);
  return {(n + alt_m) * c * std::cos(lon), (n + alt_m) * c * std::sin(lon),
          (n * (1.0 - kE2) + alt_m) * s};
}

LocalTangentPlane::LocalTangentPlane(double lat0_deg, double lon0_deg, double alt0_m)
    : origin_(GeodeticToEcef(lat0_deg, lon0_deg, alt0_m)),
      sin_lat_(std::sin(lat0_deg * kDeg)),
      cos_lat_(std::cos(lat0_deg * kDeg)),
      sin_lon_(std::sin(lon0_deg * kDeg)),
      cos_lon_(std::cos(lon0_deg * kDeg)) {}

Vec2 LocalTangentPlane::EastNorth(double lat_deg, double lon_deg, double alt_m) const {
  const Ecef p = GeodeticToEcef(lat_deg, lon_deg, alt_m);
  const double dx = p.x - origin_.x, dy = p.y - origin_.y, dz = p.z - origin_.z;
  const double east = -sin_lon_ * dx + cos_lon_ * dy;
  const double north = -sin_lat_ * cos_lon_ * dx - sin_lat_ * sin_lon_ * dy + cos_lat_ * dz;
  return {east, north};
}

}  // namespace heed::ingest
