#include "heed/attention/analysis.h"

#include <gtest/gtest.h>

namespace heed::attention {
namespace {

// A 60 s case with `n` vehicle and `n_ped` pedestrian ROI detections with head data (and
// `nohead` without), whose evidence has head data over `head_s` seconds and the given score.
CaseResult Case60(const std::string& id, size_t n, size_t n_ped, size_t nohead, double head_s,
                  double score) {
  CaseResult r;
  r.c.id = id;
  r.c.t_start = 100.0;
  r.c.t_end = 160.0;
  r.metrics.vehicle.n = n;
  r.metrics.vehicle.n_nohead = nohead;
  r.metrics.vehicle.n_fv = static_cast<size_t>(score * static_cast<double>(n));
  r.metrics.pedestrian.n = n_ped;
  r.metrics.pedestrian.n_fv = static_cast<size_t>(score * static_cast<double>(n_ped));
  if (n > 0) {
    r.metrics.vehicle_share =
        static_cast<double>(n) / static_cast<double>(n + r.metrics.pedestrian.n);
  }
  if (n + nohead > 0) {
    r.metrics.head_coverage = static_cast<double>(n + r.metrics.pedestrian.n) /
                              static_cast<double>(n + r.metrics.pedestrian.n + nohead);
  }
  CaseEvidence ev;
  ev.n_objects = 4;
  ev.head_time_s = head_s;
  ev.attention_score = score;
  r.evidence = ev;
  return r;
}

// --method heed decides a case by the head's time coverage, not by the paper's coverage of ROI
// detections: a head that turns beyond what the head tracker sees leaves detections without
// head data, yet the case has head data most of the time.
TEST(AnalysisTest, HeedDecidesByHeadTimeCoverage) {
  AnalysisOptions o;
  o.method = Method::kHeed;
  o.evidence.boundary_min = -10;  // scores on a 0..1 scale here: the boundary unclamped
  o.evidence.boundary_max = 10;
  const std::vector<CaseResult> cases = {
      Case60("a", 80, 10, 10, 55.0, 0.8),  // both coverages fine
      Case60("b", 60, 40, 10, 55.0, 0.2),
      Case60("c", 10, 20, 70, 45.0, 0.7),  // ROI coverage 0.3 (paper: insufficient), head 75 %
      Case60("d", 70, 30, 10, 25.0, 0.9),  // head data over 42 % of the time only
      Case60("e", 3, 2, 0, 58.0, 0.9),     // too few ROI detections
  };
  auto r = ClassifyCases(cases, o, nullptr);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->labels.size(), cases.size());
  EXPECT_EQ(r->labels[0].attention, "regular");
  EXPECT_EQ(r->labels[1].attention, "low");
  EXPECT_EQ(r->labels[2].attention, "regular");
  EXPECT_EQ(r->labels[3].attention, "insufficient");
  EXPECT_EQ(r->labels[4].attention, "insufficient");
  // The share is an option.
  o.evidence.min_head_time_share = 0.4;
  r = ClassifyCases(cases, o, nullptr);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->labels[3].attention, "regular");
  // The paper's method keeps docs/method.md's eligibility.
  o.method = Method::kPaper;
  r = ClassifyCases(cases, o, nullptr);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->labels[2].attention, "insufficient");
}

// The content decision is relative to the study (like the paper's cascade): the boundary lies
// between the two means of the cases' scores, so the same drivers shifted together keep their
// labels; an explicit threshold is absolute.
TEST(AnalysisTest, HeedSplitsWithinTheStudy) {
  AnalysisOptions o;
  o.method = Method::kHeed;
  o.evidence.boundary_min = -10;  // scores on a 0..1 scale here: the boundary unclamped
  o.evidence.boundary_max = 10;
  for (double shift : {0.0, 0.3}) {
    std::vector<CaseResult> cases;
    size_t k = 0;
    for (double s : {0.05, 0.08, 0.1, 0.3, 0.33, 0.36}) {
      cases.push_back(Case60("x", 80 - 5 * k, 10 + 5 * k, 10, 55.0, s + shift));
      ++k;
    }
    auto r = ClassifyCases(cases, o, nullptr);
    ASSERT_TRUE(r) << r.status().message();
    for (size_t i = 0; i < cases.size(); ++i) {
      EXPECT_EQ(r->labels[i].attention, i < 3 ? "low" : "regular") << shift << " " << i;
    }
    EXPECT_NEAR(r->model.evidence_threshold, 0.5 * (0.0767 + 0.33) + shift, 1e-3);
  }
  o.evidence.regular_threshold = 0.5;
  std::vector<CaseResult> cases;
  for (double s : {0.05, 0.3, 0.6}) cases.push_back(Case60("x", 80, static_cast<size_t>(10 + 40 * s), 10, 55.0, s));
  auto r = ClassifyCases(cases, o, nullptr);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->labels[1].attention, "low");
  EXPECT_EQ(r->labels[2].attention, "regular");
}

// A study of alike cases (attentive drivers only) is not cut in two: its two means lie inside one
// mode, and the boundary is kept within [boundary_min, boundary_max]. A study with both kinds of
// driver is split between its modes.
TEST(AnalysisTest, HeedDoesNotSplitAStudyOfAlikeCases) {
  AnalysisOptions o;
  o.method = Method::kHeed;
  auto study = [&](std::vector<double> scores) {
    std::vector<CaseResult> cases;
    for (size_t k = 0; k < scores.size(); ++k) {
      cases.push_back(Case60("x", 80 - 5 * k, 10 + 5 * k, 10, 55.0, scores[k]));
    }
    return ClassifyCases(cases, o, nullptr);
  };
  auto alike = study({0.1, 0.15, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5});
  ASSERT_TRUE(alike) << alike.status().message();
  EXPECT_DOUBLE_EQ(alike->model.evidence_threshold, o.evidence.boundary_max);
  for (const auto& l : alike->labels) EXPECT_EQ(l.attention, "regular");
  auto mixed = study({-2.0, -1.8, -1.6, 0.2, 0.3, 0.4});
  ASSERT_TRUE(mixed) << mixed.status().message();
  EXPECT_NEAR(mixed->model.evidence_threshold, 0.5 * (-1.8 + 0.3), 1e-9);
  for (size_t i = 0; i < mixed->labels.size(); ++i) {
    EXPECT_EQ(mixed->labels[i].attention, i < 3 ? "low" : "regular") << i;
  }
  // Inattentive drivers only: the boundary stays at boundary_min, everyone low.
  auto low = study({-3.0, -2.8, -2.5, -2.2, -2.0, -1.9});
  ASSERT_TRUE(low);
  EXPECT_DOUBLE_EQ(low->model.evidence_threshold, o.evidence.boundary_min);
  for (const auto& l : low->labels) EXPECT_EQ(l.attention, "low");
}

}  // namespace
}  // namespace heed::attention
