// Multi-target tracking metrics: OSPA (Schuhmacher et al. 2008) and GOSPA (alpha = 2),
// cardinality error, identity switches.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Dense>

namespace heed::tracking {

// Optimal assignment minimising the total cost of a rows x cols matrix (rows <= cols):
// result[i] = column of row i (Hungarian algorithm).
std::vector<int> MinCostAssignment(const std::vector<std::vector<double>>& cost);

// OSPA distance between point sets with cut-off c and order p (0 when both are empty).
double Ospa(const std::vector<Eigen::Vector2d>& x, const std::vector<Eigen::Vector2d>& y, double c,
            double p);
// GOSPA with alpha = 2: localisation plus c^p / 2 per missed or false target, to the 1/p.
double Gospa(const std::vector<Eigen::Vector2d>& x, const std::vector<Eigen::Vector2d>& y, double c,
             double p);

// Counts identity switches: a truth target whose assigned (within `gate` m) estimate label
// changes from one scan to the next.
class IdSwitchCounter {
 public:
  explicit IdSwitchCounter(double gate_m) : gate_(gate_m) {}
  void Add(const std::vector<int64_t>& truth_ids, const std::vector<Eigen::Vector2d>& truth,
           const std::vector<uint64_t>& labels, const std::vector<Eigen::Vector2d>& estimates);
  size_t switches() const { return switches_; }

 private:
  double gate_;
  std::map<int64_t, uint64_t> last_;
  size_t switches_ = 0;
};

}  // namespace heed::tracking
