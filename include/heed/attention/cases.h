// docs/method.md M6: cases = (drive, lap, site) (paper: "Data Split").
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/time.h"

namespace heed::attention {

struct Case {
  std::string id;  // <drive>/lap<k>/<site>
  std::string drive;
  std::string driver;
  std::string site;
  int lap = 1;
  int site_index = 0;  // position of the site in the sites file
  double t_start = 0.0;  // first and last ego.csv time inside the case
  double t_end = 0.0;
  std::vector<uint32_t> detections;  // indices into Drive::objects, in time order
  size_t n_head_samples = 0;         // head.csv rows inside the case (before conditioning)
};

// Ego position in the map frame at time q, interpolated linearly; nullopt outside ego.csv.
std::optional<Vec2> EgoPositionAt(const std::vector<EgoPose>& ego, double q);

// The cases of one drive, known from its laps, sites and ego.csv alone, and which of them
// contain a given time. With no sites, each lap is one case at site "all" (every row inside the
// lap interval belongs to it). Keeps references to `ego` and `sites`: they must outlive it.
class CaseIndex {
 public:
  CaseIndex(const DriveMeta& meta, const std::vector<EgoPose>& ego, const std::vector<Site>& sites);
  CaseIndex(const CaseIndex&) = delete;
  CaseIndex& operator=(const CaseIndex&) = delete;

  // Case skeletons (no detections yet), in lap order, then site order.
  const std::vector<Case>& cases() const { return cases_; }

  // A position in the ego time series, for fast queries in non-decreasing time.
  class Cursor {
   public:
    explicit Cursor(const std::vector<double>& ego_t) : ego_(ego_t) {}

   private:
    friend class CaseIndex;
    SortedQueryCursor ego_;
    int lap_ = -1;  // lap of the previous query, tried first
  };
  Cursor NewCursor() const { return Cursor(ego_t_); }

  // Calls fn(case_index) for each case that contains a row at time t.
  template <typename Fn>
  void ForEachCase(double t, Cursor& cursor, Fn&& fn) const {
    int lap = cursor.lap_;
    if (lap < 0 || !(t >= laps_[static_cast<size_t>(lap)].start &&
                     t < laps_[static_cast<size_t>(lap)].end)) {
      lap = FindLap(t);
      cursor.lap_ = lap;
    }
    if (lap < 0) return;
    const size_t base = static_cast<size_t>(lap) * n_sites_;
    if (whole_lap_) {
      if (slot_[base] >= 0) fn(static_cast<size_t>(slot_[base]));
      return;
    }
    const auto b = cursor.ego_.Find(t);
    if (!b) return;
    const Vec2 p = Interpolate(*b, t);
    for (size_t s = 0; s < n_sites_; ++s) {
      const int ci = slot_[base + s];
      if (ci >= 0 && PointInSite((*sites_)[s], p)) fn(static_cast<size_t>(ci));
    }
  }

 private:
  int FindLap(double t) const;
  Vec2 Interpolate(const Bracket& b, double t) const;

  const std::vector<EgoPose>* ego_;
  const std::vector<Site>* sites_;
  std::vector<LapInterval> laps_;  // sorted by start
  bool whole_lap_ = true;
  size_t n_sites_ = 1;
  std::vector<double> ego_t_;
  std::vector<int> slot_;  // (lap, site) -> index into cases_, or -1
  std::vector<Case> cases_;
};

// Splits one drive into cases, with the detections and head samples of each.
std::vector<Case> SplitCases(const Drive& drive, const std::vector<Site>& sites);

}  // namespace heed::attention
