// A small SVG writer for the report's figures: data-to-pixel scales, marks, axes, tooltips.
#pragma once

#include <string>
#include <vector>

namespace heed::report {

struct Scale {
  double d0 = 0, d1 = 1;  // data range
  double p0 = 0, p1 = 1;  // pixel range
  double operator()(double v) const {
    return d1 == d0 ? 0.5 * (p0 + p1) : p0 + (v - d0) * (p1 - p0) / (d1 - d0);
  }
};

// Escapes &, <, >, " for XML text and attributes.
std::string XmlEscape(const std::string& s);

class Svg {
 public:
  // `cls` goes on the root element; every figure carries data-marks = number of data marks.
  Svg(double width, double height, std::string cls = "fig");
  void Raw(const std::string& element) { body_ += element; }
  // Data marks (counted): a tooltip when `title` is not empty.
  void Rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& title = {}, double opacity = 1.0);
  void Circle(double x, double y, double r, const std::string& fill, const std::string& title = {});
  void Polyline(const std::vector<std::pair<double, double>>& pts, const std::string& stroke,
                double width = 1.5, const std::string& title = {});
  void Polygon(const std::vector<std::pair<double, double>>& pts, const std::string& fill,
               double opacity, const std::string& stroke = "none");
  void Line(double x0, double y0, double x1, double y1, const std::string& stroke,
            double width = 1.0, bool mark = true, const std::string& title = {});
  void Text(double x, double y, const std::string& text, const std::string& anchor = "start",
            double size = 11, const std::string& fill = "#333", bool mark = false);
  // Axes with ticks for a plot area [x0, x1] x [y0, y1] in pixels.
  void Axes(const Scale& x, const Scale& y, const std::string& x_label, const std::string& y_label,
            bool x_ticks = true);
  size_t marks() const { return marks_; }
  std::string str() const;

 private:
  double width_, height_;
  std::string cls_, body_;
  size_t marks_ = 0;
};

// Reduces a long series to about `max_points` for display, keeping each bucket's minimum and
// maximum (spikes stay visible). The data themselves are never decimated.
std::vector<std::pair<double, double>> Decimate(const std::vector<std::pair<double, double>>& pts,
                                                size_t max_points);

// Blue -> green -> yellow for u in [0, 1] (the paper's time colouring).
std::string TimeColour(double u);

}  // namespace heed::report
