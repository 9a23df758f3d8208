#include "heed/attention/analysis.h"

#include <algorithm>
#include <cmath>


namespace heed::attention {

std::string AnalysisOptions::Validate() const {
  if (auto e = head.Validate(); !e.empty()) return "head: " + e;
  if (auto e = gaze.Validate(); !e.empty()) return "gaze: " + e;
  if (auto e = eligibility.Validate(); !e.empty()) return "eligibility: " + e;
  if (auto e = kmeans.Validate(); !e.empty()) return "kmeans: " + e;
  if (auto e = evidence.Validate(); !e.empty()) return "evidence: " + e;
  return {};
}

DriveAnalysis AnalyzeDrive(const Drive& drive, const std::vector<Site>& sites,
                           const AnalysisOptions& options) {
  return AnalyzeDrive(drive, ConditionHeadYaw(drive.head, options.head), sites, options);
}

DriveAnalysis AnalyzeDrive(const Drive& drive, const ConditionedHead& head,
                           const std::vector<Site>& sites, const AnalysisOptions& options) {
  DriveAnalysis out;
  DriveSummary& s = out.summary;
  s.drive = drive.meta.drive;
  s.driver = drive.meta.driver;
  s.source = drive.source;
  s.n_object_rows = drive.objects.size();
  s.n_unknown_class_rows = drive.unknown_class_rows;
  s.n_head_rows = head.n_input;
  s.n_head_invalid = head.n_invalid;
  s.n_head_outliers = head.n_outliers;
  const CaseIndex index(drive.meta, drive.ego, sites);
  CaseMetricsAccumulator acc(index, drive.meta.eye_point_m, head, options.gaze,
                             options.NeedsDetections());
  for (size_t i = 0; i < drive.objects.size(); ++i) {
    acc.AddDetection(drive.objects[i], static_cast<uint32_t>(i));
  }
  for (const HeadSample& h : drive.head) acc.AddHeadSample(h.t);
  const std::vector<size_t> head_samples = acc.head_samples();
  std::vector<CaseMetricsResult> metrics = acc.Finish();
  s.n_cases = index.cases().size();
  out.cases = AssembleCaseResults(index, head_samples, std::move(metrics));
  if (options.method == Method::kHeed) {
    std::vector<double> down, pitched;
    for (const HeadSample& h : drive.head) {
      if (std::isnan(h.pitch_deg)) continue;
      pitched.push_back(h.t);
      if (h.pitch_deg < options.evidence.head_down_pitch_deg) down.push_back(h.t);
    }
    const HeadContext ctx(std::move(down), std::move(pitched), head, drive.ego,
                          options.evidence);
    AddEvidence(drive.ego, ctx, options, &out.cases);
  }
  return out;
}

void AddEvidence(const std::vector<EgoPose>& ego, const HeadContext& head,
                 const AnalysisOptions& options, std::vector<CaseResult>* cases) {
  // What the head rests on: fixations of every case, the head's gain and lag from all of them
  // (one drive, one head), then each fixation explained.
  const FixationOptions& fo = options.evidence.fixation;
  std::vector<Scene> scenes;
  scenes.reserve(cases->size());
  for (const CaseResult& r : *cases) {
    scenes.push_back(SceneOf(r.detections, ego, head, r.c.t_start, r.c.t_end, options.evidence));
  }
  const HeadCalibration cal = CalibrateHead(scenes, fo);
  for (size_t c = 0; c < cases->size(); ++c) {
    CaseResult& r = (*cases)[c];
    r.evidence = ComputeCaseEvidence(r.detections, ego, head, r.c.t_start, r.c.t_end,
                                     options.evidence);
    Scene& s = scenes[c];
    ExplainFixations(s.head, s.tracks, cal, fo, &s.fixations);
    r.evidence->calibration = cal;
    r.evidence->content = SummariseFixations(s.fixations);
    // The decision's score: content and timing evidence, each in its own scale (EvidenceOptions);
    // `limiting` names the one further below its typical study boundary on heed's own worlds
    // (content -4.4, timing 0.47: reported, not deciding).
    CaseEvidence& ev = *r.evidence;
    const EvidenceOptions& eo = options.evidence;
    ev.content_score = ContentScore(ev.content, eo);
    const double content_term = ev.content_score / eo.content_scale;
    const double timing_term = ev.timing_score / eo.timing_scale;
    ev.attention_score = content_term + timing_term;
    ev.limiting = content_term - (-4.4 / eo.content_scale) <= timing_term - 0.47 / eo.timing_scale
                      ? "content"
                      : ev.timing_limiting;
    if (!options.keep_detections) {
      r.detections.clear();
      r.detections.shrink_to_fit();
    }
  }
}

std::vector<CaseResult> AssembleCaseResults(const CaseIndex& index,
                                            const std::vector<size_t>& head_samples,
                                            std::vector<CaseMetricsResult> metrics) {
  std::vector<CaseResult> out;
  out.reserve(index.cases().size());
  for (size_t c = 0; c < index.cases().size(); ++c) {
    CaseResult r;
    r.c = index.cases()[c];
    r.c.n_head_samples = head_samples[c];
    r.metrics = metrics[c].metrics;
    r.detections = std::move(metrics[c].detections);
    out.push_back(std::move(r));
  }
  return out;
}

Result<StudyClassification> ClassifyCases(const std::vector<CaseResult>& cases,
                                          const AnalysisOptions& options,
                                          const CascadeModel* model) {
  std::vector<CaseFeatures> features;
  features.reserve(cases.size());
  for (const auto& c : cases) features.push_back(FeaturesOf(c.metrics));
  StudyClassification out;
  if (options.method == Method::kPaper) {
    if (model != nullptr) {
      if (model->method != "paper") {
        return InvalidInput("the model was fitted with --method " + model->method +
                            "; analyse with the same method");
      }
      out.model = *model;
    } else {
      auto fitted = FitCascade(features, options.eligibility, options.kmeans);
      if (!fitted) return fitted.status();
      out.model = std::move(*fitted);
      out.fitted = true;
    }
    out.labels = ApplyCascade(out.model, features, options.eligibility);
    return out;
  }
  // Method::kHeed: the evidence decides attention with an absolute threshold; the scenario
  // comes from the M8 scenario classifier.
  if (model != nullptr) {
    if (model->method != "heed") {
      return InvalidInput("the model was fitted with --method " + model->method +
                          "; analyse with the same method");
    }
    out.model = *model;
  } else {
    std::vector<std::vector<double>> shares;
    for (const auto& f : features) {
      if (IsEligible(f, options.eligibility)) shares.push_back({*f.vehicle_share});
    }
    KMeansOptions ko = options.kmeans;
    ko.k = 2;
    auto km = KMeans(shares, ko);
    if (!km) return km.status().WithContext("scenario classifier");
    out.model.method = "heed";
    BinaryClassifier& sc = out.model.scenario;
    sc.name = "scenario";
    sc.features = {"vehicle_share"};
    sc.centroids = {km->centroids[0], km->centroids[1]};
    sc.sizes = {km->sizes[0], km->sizes[1]};
    sc.positive = km->centroids[1][0] > km->centroids[0][0] ? 1 : 0;
    sc.labels[static_cast<size_t>(sc.positive)] = "I";
    sc.labels[static_cast<size_t>(1 - sc.positive)] = "II";
    out.fitted = true;
  }
  out.labels.resize(cases.size());
  std::vector<double> scores;
  for (size_t i = 0; i < cases.size(); ++i) {
    CaseLabels& l = out.labels[i];
    const CaseFeatures& f = features[i];
    const auto& ev = cases[i].evidence;
    // Eligible by the evidence's own coverage: head data over enough of the case's time. (The
    // paper's coverage of ROI detections drops a case whenever the head turns beyond what the
    // head tracker sees, which is a look to the side, not a lack of data.)
    const double span_s = cases[i].c.t_end - cases[i].c.t_start;
    l.eligible = ev.has_value() && ev->n_objects > 0 &&
                 f.n_vehicle + f.n_pedestrian >= options.eligibility.min_detections &&
                 ev->head_time_s >= options.evidence.min_head_time_share * span_s;
    if (!l.eligible) {
      l.attention = "insufficient";
      continue;
    }
    scores.push_back(ev->attention_score);
  }
  if (model == nullptr) {
    if (!std::isnan(options.evidence.regular_threshold)) {
      out.model.evidence_threshold = options.evidence.regular_threshold;
    } else {
      // Relative to the study, like the paper's cascade: two means of the cases' scores, the
      // boundary half-way between them.
      std::vector<std::vector<double>> pts;
      for (double v : scores) pts.push_back({v});
      KMeansOptions ko = options.kmeans;
      ko.k = 2;
      auto km = KMeans(pts, ko);
      if (!km) return km.status().WithContext("attention classifier");
      // A study whose cases are all alike (attentive drivers only) has its two means inside one
      // mode: the boundary is kept within the range seen between real modes on heed's worlds.
      out.model.evidence_threshold =
          std::clamp(0.5 * (km->centroids[0][0] + km->centroids[1][0]),
                     options.evidence.boundary_min, options.evidence.boundary_max);
    }
  }
  for (size_t i = 0; i < cases.size(); ++i) {
    CaseLabels& l = out.labels[i];
    if (!l.eligible) continue;
    const CaseFeatures& f = features[i];
    const auto& ev = cases[i].evidence;
    auto score = [](double e) { return std::isnan(e) ? 0.0 : 2.0 * e - 1.0; };
    l.s_vehicle = score(ev->evidence_vehicle);
    l.s_pedestrian = score(ev->evidence_pedestrian);
    l.attention = ev->attention_score >= out.model.evidence_threshold ? "regular" : "low";
    l.scenario = out.model.scenario.labels[static_cast<size_t>(
        out.model.scenario.Nearest({*f.vehicle_share}))];
  }
  return out;
}

}  // namespace heed::attention
