#include "heed/attention/cases.h"

#include <algorithm>
#include <cmath>
#include <future>
#include <limits>
#include <numeric>

#include <fmt/format.h>

namespace heed::attention {

std::optional<Vec2> EgoPositionAt(const std::vector<EgoPose>& ego, double q) {
  if (ego.empty() || !(q >= ego.front().t) || !(q <= ego.back().t)) return std::nullopt;
  const auto it = std::lower_bound(ego.begin(), ego.end(), q,
                                   [](const EgoPose& e, double v) { return e.t < v; });
  const EgoPose& c = *it;
  if (c.t == q) return Vec2{c.x_m, c.y_m};
  const EgoPose& a = *(it - 1);
  const double u = (q - a.t) / (c.t - a.t);
  return Vec2{a.x_m + u * (c.x_m - a.x_m), a.y_m + u * (c.y_m - a.y_m)};
}

CaseIndex::CaseIndex(const DriveMeta& meta, const std::vector<EgoPose>& ego,
                     const std::vector<Site>& sites)
    : ego_(&ego), sites_(&sites), laps_(meta.laps) {
  if (laps_.empty()) laps_.push_back(LapInterval{});  // the whole drive is lap 1
  std::sort(laps_.begin(), laps_.end(),
            [](const LapInterval& a, const LapInterval& b) { return a.start < b.start; });
  whole_lap_ = sites.empty();
  n_sites_ = whole_lap_ ? 1 : sites.size();
  ego_t_.resize(ego.size());
  for (size_t i = 0; i < ego.size(); ++i) ego_t_[i] = ego[i].t;
  // Ego samples decide which (lap, site) pairs exist and their time span.
  const size_t n_slots = laps_.size() * n_sites_;
  std::vector<double> t0(n_slots, std::numeric_limits<double>::infinity());
  std::vector<double> t1(n_slots, -std::numeric_limits<double>::infinity());
  for (const EgoPose& e : ego) {
    const int lap = FindLap(e.t);
    if (lap < 0) continue;
    for (size_t s = 0; s < n_sites_; ++s) {
      if (whole_lap_ || PointInSite(sites[s], {e.x_m, e.y_m})) {
        const size_t k = static_cast<size_t>(lap) * n_sites_ + s;
        t0[k] = std::min(t0[k], e.t);
        t1[k] = std::max(t1[k], e.t);
      }
    }
  }
  std::vector<size_t> order;
  for (size_t k = 0; k < n_slots; ++k) {
    if (t0[k] <= t1[k]) order.push_back(k);
  }
  // Lap number order, then site order.
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const int la = laps_[a / n_sites_].lap, lb = laps_[b / n_sites_].lap;
    return la != lb ? la < lb : a % n_sites_ < b % n_sites_;
  });
  slot_.assign(n_slots, -1);
  for (size_t k : order) {
    slot_[k] = static_cast<int>(cases_.size());
    Case c;
    c.drive = meta.drive;
    c.driver = meta.driver;
    c.lap = laps_[k / n_sites_].lap;
    c.site_index = static_cast<int>(k % n_sites_);
    c.site = whole_lap_ ? "all" : sites[k % n_sites_].name;
    c.id = fmt::format("{}/lap{}/{}", c.drive, c.lap, c.site);
    c.t_start = t0[k];
    c.t_end = t1[k];
    cases_.push_back(std::move(c));
  }
}

int CaseIndex::FindLap(double q) const {
  // Last lap with start <= q, if q is before its end.
  const auto it = std::upper_bound(laps_.begin(), laps_.end(), q,
                                   [](double v, const LapInterval& l) { return v < l.start; });
  if (it == laps_.begin()) return -1;
  const auto& l = *(it - 1);
  return q < l.end ? static_cast<int>(it - 1 - laps_.begin()) : -1;
}

Vec2 CaseIndex::Interpolate(const Bracket& b, double q) const {
  const EgoPose& a = (*ego_)[b.before];
  if (b.exact) return Vec2{a.x_m, a.y_m};
  const EgoPose& c = (*ego_)[b.after];
  const double u = (q - a.t) / (c.t - a.t);
  return Vec2{a.x_m + u * (c.x_m - a.x_m), a.y_m + u * (c.y_m - a.y_m)};
}

std::vector<Case> SplitCases(const Drive& drive, const std::vector<Site>& sites) {
  const CaseIndex index(drive.meta, drive.ego, sites);
  std::vector<Case> cases = index.cases();
  // Detections and head samples touch different members of the cases: two threads.
  auto objects_pass = std::async(std::launch::async, [&] {
    auto cursor = index.NewCursor();
    for (size_t i = 0; i < drive.objects.size(); ++i) {
      index.ForEachCase(drive.objects[i].t, cursor, [&](size_t c) {
        cases[c].detections.push_back(static_cast<uint32_t>(i));
      });
    }
  });
  auto cursor = index.NewCursor();
  for (const HeadSample& h : drive.head) {
    index.ForEachCase(h.t, cursor, [&](size_t c) { ++cases[c].n_head_samples; });
  }
  objects_pass.get();
  return cases;
}

}  // namespace heed::attention
