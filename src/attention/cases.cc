#include "heed/attention/cases.h"

#include <algorithm>
#include <cmath>
#include <future>
#include <limits>

#include <fmt/format.h>

#include "heed/core/time.h"

namespace heed::attention {
namespace {

// Lap index containing time q in sorted, non-overlapping laps, or -1.
class LapLookup {
 public:
  explicit LapLookup(const std::vector<LapInterval>& laps) : laps_(laps) {}
  int Find(double q) const {
    // Last lap with start <= q.
    const auto it = std::upper_bound(laps_.begin(), laps_.end(), q,
                                     [](double v, const LapInterval& l) { return v < l.start; });
    if (it == laps_.begin()) return -1;
    const auto& l = *(it - 1);
    return q < l.end ? static_cast<int>(it - 1 - laps_.begin()) : -1;
  }

 private:
  const std::vector<LapInterval>& laps_;
};

std::optional<Vec2> Interp(const std::vector<EgoPose>& ego, const Bracket& b, double q) {
  const EgoPose& a = ego[b.before];
  if (b.exact) return Vec2{a.x_m, a.y_m};
  const EgoPose& c = ego[b.after];
  const double u = (q - a.t) / (c.t - a.t);
  return Vec2{a.x_m + u * (c.x_m - a.x_m), a.y_m + u * (c.y_m - a.y_m)};
}

}  // namespace

std::optional<Vec2> EgoPositionAt(const std::vector<EgoPose>& ego, double q) {
  if (ego.empty() || !(q >= ego.front().t) || !(q <= ego.back().t)) return std::nullopt;
  const auto it = std::lower_bound(ego.begin(), ego.end(), q,
                                   [](const EgoPose& e, double v) { return e.t < v; });
  const size_t after = static_cast<size_t>(it - ego.begin());
  if (ego[after].t == q) return Interp(ego, {after, after, true}, q);
  return Interp(ego, {after - 1, after, false}, q);
}

std::vector<Case> SplitCases(const Drive& drive, const std::vector<Site>& sites) {
  std::vector<LapInterval> laps = drive.meta.laps;
  if (laps.empty()) laps.push_back(LapInterval{});  // whole drive is lap 1
  const LapLookup lap_of(laps);
  const bool whole_lap = sites.empty();
  const size_t n_sites = whole_lap ? 1 : sites.size();
  // Slot (lap, site) -> case index, or -1.
  std::vector<int> slot(laps.size() * n_sites, -1);
  std::vector<Case> cases;
  auto slot_case = [&](size_t lap, size_t site) -> Case& {
    int& s = slot[lap * n_sites + site];
    if (s < 0) {
      s = static_cast<int>(cases.size());
      Case c;
      c.drive = drive.meta.drive;
      c.driver = drive.meta.driver;
      c.lap = laps[lap].lap;
      c.site = whole_lap ? "all" : sites[site].name;
      c.site_index = static_cast<int>(site);
      c.id = fmt::format("{}/lap{}/{}", c.drive, c.lap, c.site);
      c.t_start = std::numeric_limits<double>::infinity();
      c.t_end = -std::numeric_limits<double>::infinity();
      cases.push_back(std::move(c));
    }
    return cases[static_cast<size_t>(s)];
  };
  // Ego samples decide which (lap, site) pairs exist and their time span.
  for (const EgoPose& e : drive.ego) {
    const int lap = lap_of.Find(e.t);
    if (lap < 0) continue;
    for (size_t s = 0; s < n_sites; ++s) {
      if (whole_lap || PointInSite(sites[s], {e.x_m, e.y_m})) {
        Case& c = slot_case(static_cast<size_t>(lap), s);
        c.t_start = std::min(c.t_start, e.t);
        c.t_end = std::max(c.t_end, e.t);
      }
    }
  }
  // Rows join an existing case when their time is in its lap and the ego position is inside.
  std::vector<double> ego_t(drive.ego.size());
  for (size_t i = 0; i < drive.ego.size(); ++i) ego_t[i] = drive.ego[i].t;
  auto assign = [&](double t, auto&& add, SortedQueryCursor& cursor) {
    const int lap = lap_of.Find(t);
    if (lap < 0) return;
    if (whole_lap) {
      const int s = slot[static_cast<size_t>(lap)];
      if (s >= 0) add(cases[static_cast<size_t>(s)]);
      return;
    }
    const auto b = cursor.Find(t);
    if (!b) return;
    const auto p = Interp(drive.ego, *b, t);
    for (size_t s = 0; s < n_sites; ++s) {
      const int ci = slot[static_cast<size_t>(lap) * n_sites + s];
      if (ci >= 0 && PointInSite(sites[s], *p)) add(cases[static_cast<size_t>(ci)]);
    }
  };
  // Detections and head samples touch different members of the cases: two threads.
  auto objects_pass = std::async(std::launch::async, [&] {
    SortedQueryCursor cursor(ego_t);
    for (size_t i = 0; i < drive.objects.size(); ++i) {
      assign(drive.objects[i].t, [i](Case& c) { c.detections.push_back(static_cast<uint32_t>(i)); },
             cursor);
    }
  });
  {
    SortedQueryCursor cursor(ego_t);
    for (const HeadSample& h : drive.head) {
      assign(h.t, [](Case& c) { ++c.n_head_samples; }, cursor);
    }
  }
  objects_pass.get();
  std::sort(cases.begin(), cases.end(), [](const Case& a, const Case& b) {
    return a.lap != b.lap ? a.lap < b.lap : a.site_index < b.site_index;
  });
  return cases;
}

}  // namespace heed::attention
