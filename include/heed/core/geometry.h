// Planar geometry (docs/method.md M6): points and polygons in a metric plane.
#pragma once

#include <string>
#include <vector>

namespace heed {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

// A simple polygon given by its vertices (closing vertex optional).
struct Polygon {
  std::vector<Vec2> vertices;
};

// Even-odd rule; a point on an edge or vertex counts as inside.
// `tolerance_m` is the distance from an edge within which a point is "on" it.
bool PointInPolygon(const Polygon& polygon, Vec2 p, double tolerance_m = 1e-9);
// True when p lies within `tolerance_m` of an edge of the polygon.
bool OnPolygonBoundary(const Polygon& polygon, Vec2 p, double tolerance_m = 1e-9);
// Even-odd crossing test alone (boundary points may go either way).
bool EvenOddCrossing(const Polygon& polygon, Vec2 p);

// Axis-aligned bounding box, for a quick reject before PointInPolygon.
struct Box2 {
  double min_x = 0.0, min_y = 0.0, max_x = 0.0, max_y = 0.0;
  bool Contains(Vec2 p, double margin = 0.0) const {
    return p.x >= min_x - margin && p.x <= max_x + margin && p.y >= min_y - margin &&
           p.y <= max_y + margin;
  }
};
Box2 BoundingBox(const Polygon& polygon);

}  // namespace heed
