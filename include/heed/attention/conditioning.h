// docs/method.md M3: head-yaw conditioning (paper: "Filtering", head orientation).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/time.h"

namespace heed::attention {

struct HeadConditioningOptions {
  double min_confidence = 0.5;            // step 1: rows below are dropped
  double hampel_half_window_s = 0.5;      // step 2: neighbours with |t_j - t_i| <= this
  int hampel_min_samples = 3;             // step 2: fewer neighbours -> no decision (kept)
  double hampel_n_sigma = 3.0;            // step 2: threshold = max(n_sigma * s, min)
  double hampel_min_threshold_deg = 2.0;
  double smoothing_half_window_s = 0.1;   // step 3: centred moving average
  double max_gap_s = 0.5;                 // step 4: interpolation partner at most this apart
  // Empty when valid, else a message naming the field.
  std::string Validate() const;
};

// The conditioned head-yaw signal of one drive, ready to be sampled at any time.
struct ConditionedHead {
  std::vector<double> t;        // strictly increasing
  std::vector<double> yaw_rad;  // conditioned yaw, vehicle frame, left positive
  size_t n_input = 0;           // rows in head.csv
  size_t n_invalid = 0;         // step 1: non-finite yaw or low confidence
  size_t n_outliers = 0;        // step 2
  double max_gap_s = 0.5;

  // Step 4: yaw at time `q`, or nullopt when there is no head data at q.
  std::optional<double> YawAt(double q) const;
};

ConditionedHead ConditionHeadYaw(const std::vector<HeadSample>& head,
                                 const HeadConditioningOptions& options);
// Step 1 alone: whether a head.csv row takes part in conditioning.
bool KeptByStep1(const HeadSample& h, const HeadConditioningOptions& options);
// Steps 2-3 on the samples that passed step 1 (times strictly increasing, yaw in degrees), for
// callers that filter while they read; `n_input` is the number of rows before step 1.
ConditionedHead ConditionStep1Samples(std::vector<double> t, std::vector<double> y,
                                      size_t n_input, const HeadConditioningOptions& options);

// Samples a ConditionedHead at non-decreasing query times in amortised O(1).
class HeadSampler {
 public:
  explicit HeadSampler(const ConditionedHead& head) : head_(head), cursor_(head.t) {}
  std::optional<double> YawAt(double q);

 private:
  const ConditionedHead& head_;
  SortedQueryCursor cursor_;
};

}  // namespace heed::attention
