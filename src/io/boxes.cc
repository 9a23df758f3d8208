#include "heed/io/boxes.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "heed/core/csv.h"

namespace heed::io {

Result<BoxesCsvSummary> ReadBoxesCsv(const std::string& path, double min_score) {
  auto r = CsvReader::Open(path);
  if (!r) return r.status();
  CsvReader& csv = **r;
  int c[7];
  const char* names[7] = {"t", "frame", "class", "x1", "y1", "x2", "y2"};
  for (int i = 0; i < 7; ++i) {
    auto col = csv.RequireColumn(names[i]);
    if (!col) return col.status();
    c[i] = *col;
  }
  const int score_col = csv.Column("score");
  BoxesCsvSummary out;
  std::set<long long> done;  // frames whose rows have ended
  while (csv.Next()) {
    ++out.rows;
    auto t = csv.Double(c[0]);
    if (!t) return t.status();
    if (!std::isfinite(*t)) return csv.RowError(c[0], "time is not finite");
    auto frame = csv.Int(c[1]);
    if (!frame) return frame.status();
    if (*frame < 0) return csv.RowError(c[1], "frame must be >= 0");
    double v[4];
    for (int k = 0; k < 4; ++k) {
      auto x = csv.Double(c[3 + k]);
      if (!x) return x.status();
      if (!std::isfinite(*x)) return csv.RowError(c[3 + k], "not finite");
      v[k] = *x;
    }
    if (!(v[2] > v[0]) || !(v[3] > v[1])) {
      return csv.RowError("empty box: x2 must be greater than x1 and y2 greater than y1");
    }
    // Frame order and time order, whatever the class or score of the row.
    if (!out.frames.empty() && out.frames.back().frame == *frame) {
      if (*t != out.frames.back().t) {
        return csv.RowError(c[0], fmt::format("frame {} has time {} on an earlier row", *frame,
                                              out.frames.back().t));
      }
    } else {
      if (!out.frames.empty()) {
        if (*t <= out.frames.back().t) {
          return csv.RowError(c[0],
                              "time does not increase from one frame to the next; rows "
                              "must be sorted by time");
        }
        done.insert(out.frames.back().frame);
      }
      if (done.contains(*frame)) {
        return csv.RowError(c[1], fmt::format("frame {} appears again; the rows of a frame must "
                                              "be together",
                                              *frame));
      }
      out.frames.push_back({*t, *frame, {}});
    }
    const ObjectClass cls = ParseObjectClass(csv.Field(c[2]));
    if (cls == ObjectClass::kUnknown) {
      ++out.unknown_class;
      continue;
    }
    Box2D b;
    b.x1 = v[0];
    b.y1 = v[1];
    b.x2 = v[2];
    b.y2 = v[3];
    b.cls = cls;
    if (const auto size = FinerVehicleSize(csv.Field(c[2]))) {
      b.length_m = size->length_m;
      b.width_m = size->width_m;
    }
    if (score_col >= 0) {
      auto s = csv.Double(score_col);
      if (!s) return s.status();
      if (!std::isfinite(*s)) return csv.RowError(score_col, "not finite");
      b.score = *s;
      if (*s < min_score) {
        ++out.below_score;
        continue;
      }
    }
    out.frames.back().boxes.push_back(b);
  }
  if (!csv.status().ok()) return csv.status();
  if (out.rows == 0) return InvalidInput(path + ": no boxes (header only)");
  return out;
}

}  // namespace heed::io
