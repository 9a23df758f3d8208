#include "heed/core/geometry.h"

#include <algorithm>
#include <cmath>

namespace heed {
namespace {

// Distance from p to segment ab.
double SegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  double u = 0.0;
  if (len2 > 0.0) u = std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / len2, 0.0, 1.0);
  const double cx = a.x + u * dx - p.x, cy = a.y + u * dy - p.y;
  return std::sqrt(cx * cx + cy * cy);
}

}  // namespace

bool OnPolygonBoundary(const Polygon& polygon, Vec2 p, double tolerance_m) {
  const auto& v = polygon.vertices;
  const size_t n = v.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    if (SegmentDistance(p, v[j], v[i]) <= tolerance_m) return true;
  }
  return false;
}

bool EvenOddCrossing(const Polygon& polygon, Vec2 p) {
  const auto& v = polygon.vertices;
  const size_t n = v.size();
  bool inside = false;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 a = v[j], b = v[i];
    if ((b.y > p.y) != (a.y > p.y)) {
      const double x_cross = b.x + (p.y - b.y) * (a.x - b.x) / (a.y - b.y);
      if (p.x < x_cross) inside = !inside;
    }
  }
  return inside;
}

bool PointInPolygon(const Polygon& polygon, Vec2 p, double tolerance_m) {
  if (polygon.vertices.size() < 3) return false;
  return OnPolygonBoundary(polygon, p, tolerance_m) || EvenOddCrossing(polygon, p);
}

Box2 BoundingBox(const Polygon& polygon) {
  Box2 box;
  if (polygon.vertices.empty()) return box;
  box.min_x = box.max_x = polygon.vertices[0].x;
  box.min_y = box.max_y = polygon.vertices[0].y;
  for (const Vec2& p : polygon.vertices) {
    box.min_x = std::min(box.min_x, p.x);
    box.max_x = std::max(box.max_x, p.x);
    box.min_y = std::min(box.min_y, p.y);
    box.max_y = std::max(box.max_y, p.y);
  }
  return box;
}

}  // namespace heed
