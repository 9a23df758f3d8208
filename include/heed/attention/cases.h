// METHOD.md M6: cases = (drive, lap, site) (paper: "Data Split").
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "heed/core/drive.h"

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

// Splits one drive into cases. With no sites, each lap is one case at site "all" (every
// row inside the lap interval belongs to it). Cases come in lap order, then site order.
std::vector<Case> SplitCases(const Drive& drive, const std::vector<Site>& sites);

}  // namespace heed::attention
