#include "heed/report/svg.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace heed::report {
namespace {

std::string Title(const std::string& t) {
  return t.empty() ? std::string() : "<title>" + XmlEscape(t) + "</title>";
}

// "Nice" tick step for a range.
double TickStep(double range, int target) {
  if (!(range > 0)) return 1.0;
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double n = raw / mag;
  return (n < 1.5 ? 1 : n < 3.5 ? 2 : n < 7.5 ? 5 : 10) * mag;
}

}  // namespace

std::string XmlEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

Svg::Svg(double width, double height, std::string cls)
    : width_(width), height_(height), cls_(std::move(cls)) {}

void Svg::Rect(double x, double y, double w, double h, const std::string& fill,
               const std::string& title, double opacity) {
  ++marks_;
  body_ += fmt::format(R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="{}")",
                       x, y, std::max(0.0, w), std::max(0.0, h), fill);
  if (opacity < 1.0) body_ += fmt::format(R"( fill-opacity="{:.2f}")", opacity);
  body_ += title.empty() ? "/>" : ">" + Title(title) + "</rect>";
}

void Svg::Circle(double x, double y, double r, const std::string& fill, const std::string& title) {
  ++marks_;
  body_ += fmt::format(R"(<circle cx="{:.1f}" cy="{:.1f}" r="{:.1f}" fill="{}")", x, y, r, fill);
  body_ += title.empty() ? "/>" : ">" + Title(title) + "</circle>";
}

void Svg::Polyline(const std::vector<std::pair<double, double>>& pts, const std::string& stroke,
                   double width, const std::string& title) {
  if (pts.size() < 2) return;
  ++marks_;
  std::string d;
  d.reserve(pts.size() * 12);
  for (const auto& [x, y] : pts) d += fmt::format("{:.1f},{:.1f} ", x, y);
  body_ += fmt::format(R"(<polyline fill="none" stroke="{}" stroke-width="{:.1f}" points="{}")",
                       stroke, width, d);
  body_ += title.empty() ? "/>" : ">" + Title(title) + "</polyline>";
}

void Svg::Polygon(const std::vector<std::pair<double, double>>& pts, const std::string& fill,
                  double opacity, const std::string& stroke) {
  if (pts.size() < 3) return;
  ++marks_;
  std::string d;
  for (const auto& [x, y] : pts) d += fmt::format("{:.1f},{:.1f} ", x, y);
  body_ += fmt::format(R"(<polygon fill="{}" fill-opacity="{:.2f}" stroke="{}" points="{}"/>)",
                       fill, opacity, stroke, d);
}

void Svg::Line(double x0, double y0, double x1, double y1, const std::string& stroke, double width,
               bool mark, const std::string& title) {
  if (mark) ++marks_;
  body_ += fmt::format(
      R"(<line x1="{:.1f}" y1="{:.1f}" x2="{:.1f}" y2="{:.1f}" stroke="{}" stroke-width="{:.1f}")",
      x0, y0, x1, y1, stroke, width);
  body_ += title.empty() ? "/>" : ">" + Title(title) + "</line>";
}

void Svg::Text(double x, double y, const std::string& text, const std::string& anchor, double size,
               const std::string& fill, bool mark) {
  if (mark) ++marks_;
  body_ += fmt::format(R"(<text x="{:.1f}" y="{:.1f}" text-anchor="{}" font-size="{:.0f}" fill="{}">{}</text>)",
                       x, y, anchor, size, fill, XmlEscape(text));
}

void Svg::Axes(const Scale& x, const Scale& y, const std::string& x_label,
               const std::string& y_label, bool x_ticks) {
  const double left = std::min(x.p0, x.p1), right = std::max(x.p0, x.p1);
  const double top = std::min(y.p0, y.p1), bottom = std::max(y.p0, y.p1);
  Line(left, bottom, right, bottom, "#555", 1, false);
  Line(left, top, left, bottom, "#555", 1, false);
  for (const Scale* s : {&x, &y}) {
    if (s == &x && !x_ticks) continue;
    const double lo = std::min(s->d0, s->d1), hi = std::max(s->d0, s->d1);
    const double step = TickStep(hi - lo, 6);
    for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) {
      const std::string label = fmt::format("{:g}", std::abs(v) < 1e-12 ? 0.0 : v);
      if (s == &x) {
        Line((*s)(v), bottom, (*s)(v), bottom + 4, "#555", 1, false);
        Text((*s)(v), bottom + 15, label, "middle", 10);
      } else {
        Line(left - 4, (*s)(v), left, (*s)(v), "#555", 1, false);
        Text(left - 6, (*s)(v) + 3, label, "end", 10);
      }
    }
  }
  Text(0.5 * (left + right), bottom + 30, x_label, "middle", 11);
  body_ += fmt::format(
      R"~(<text transform="translate({:.1f},{:.1f}) rotate(-90)" text-anchor="middle" font-size="11" fill="#333">{}</text>)~",
      left - 38, 0.5 * (top + bottom), XmlEscape(y_label));
}

std::string Svg::str() const {
  return fmt::format(
      R"(<svg xmlns="http://www.w3.org/2000/svg" class="{}" data-marks="{}" width="{:.0f}" height="{:.0f}" viewBox="0 0 {:.0f} {:.0f}" font-family="sans-serif">{}</svg>)",
      cls_, marks_, width_, height_, width_, height_, body_);
}

std::vector<std::pair<double, double>> Decimate(const std::vector<std::pair<double, double>>& pts,
                                                size_t max_points) {
  if (pts.size() <= max_points || max_points < 4) return pts;
  const size_t buckets = max_points / 2;
  const double per = static_cast<double>(pts.size()) / static_cast<double>(buckets);
  std::vector<std::pair<double, double>> out;
  out.reserve(max_points);
  for (size_t b = 0; b < buckets; ++b) {
    const size_t lo = static_cast<size_t>(b * per);
    const size_t hi = std::min(pts.size(), static_cast<size_t>((b + 1) * per));
    if (lo >= hi) continue;
    size_t imin = lo, imax = lo;
    for (size_t i = lo; i < hi; ++i) {
      if (pts[i].second < pts[imin].second) imin = i;
      if (pts[i].second > pts[imax].second) imax = i;
    }
    out.push_back(pts[std::min(imin, imax)]);
    if (imin != imax) out.push_back(pts[std::max(imin, imax)]);
  }
  return out;
}

std::string TimeColour(double u) {
  u = std::clamp(u, 0.0, 1.0);
  // Three stops: blue (40,80,200), green (40,170,90), yellow (240,210,40).
  auto mix = [](double a, double b, double t) { return static_cast<int>(a + (b - a) * t); };
  int r, g, b;
  if (u < 0.5) {
    const double t = u / 0.5;
    r = mix(40, 40, t);
    g = mix(80, 170, t);
    b = mix(200, 90, t);
  } else {
    const double t = (u - 0.5) / 0.5;
    r = mix(40, 240, t);
    g = mix(170, 210, t);
    b = mix(90, 40, t);
  }
  return fmt::format("#{:02x}{:02x}{:02x}", r, g, b);
}

}  // namespace heed::report
