// Geodetic positions (sensor_msgs/NavSatFix) into a local metric map frame: the east-north-up
// tangent plane about a reference point (the first fix), exact on the WGS84 ellipsoid
// (geodetic -> ECEF -> ENU rotation), so x = east, y = north in metres (docs/method.md M1).
#pragma once

#include "heed/core/geometry.h"

namespace heed::ingest {

struct Ecef {
  double x = 0, y = 0, z = 0;
};
// WGS84 geodetic (degrees, metres above the ellipsoid) to earth-centred earth-fixed metres.
Ecef GeodeticToEcef(double lat_deg, double lon_deg, double alt_m);

class LocalTangentPlane {
 public:
  LocalTangentPlane(double lat0_deg, double lon0_deg, double alt0_m);
  // East and north of the reference point, metres (up is dropped).
  Vec2 EastNorth(double lat_deg, double lon_deg, double alt_m) const;

 private:
  Ecef origin_;
  double sin_lat_, cos_lat_, sin_lon_, cos_lon_;
};

}  // namespace heed::ingest
