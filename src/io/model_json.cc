#include "heed/io/model_json.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "heed/core/config_file.h"

namespace heed::io {
namespace {

using nlohmann::json;
constexpr const char* kFormat = "heed-attention-model";
constexpr int kVersion = 1;

json ClassifierToJson(const attention::BinaryClassifier& c) {
  return {{"features", c.features},
          {"centroids", {c.centroids[0], c.centroids[1]}},
          {"labels", {c.labels[0], c.labels[1]}},
          {"sizes", {c.sizes[0], c.sizes[1]}},
          {"positive", c.positive}};
}

Result<attention::BinaryClassifier> ClassifierFromJson(const json& j, const std::string& name,
                                                       size_t dim, const std::string& path) {
  const std::string where = fmt::format("{}: key 'classifiers.{}'", path, name);
  try {
    attention::BinaryClassifier c;
    c.name = name;
    c.features = j.at("features").get<std::vector<std::string>>();
    const auto& cents = j.at("centroids");
    if (!cents.is_array() || cents.size() != 2) return InvalidInput(where + ": needs 2 centroids");
    for (size_t k = 0; k < 2; ++k) {
      c.centroids[k] = cents[k].get<std::vector<double>>();
      if (c.centroids[k].size() != dim) {
        return InvalidInput(fmt::format("{}: centroid {} has {} values, expected {}", where, k,
                                        c.centroids[k].size(), dim));
      }
      for (double v : c.centroids[k]) {
        if (!std::isfinite(v)) return InvalidInput(where + ": non-finite centroid");
      }
    }
    const auto labels = j.at("labels").get<std::vector<std::string>>();
    if (labels.size() != 2) return InvalidInput(where + ": needs 2 labels");
    c.labels = {labels[0], labels[1]};
    const auto sizes = j.value("sizes", std::vector<size_t>{0, 0});
    if (sizes.size() == 2) c.sizes = {sizes[0], sizes[1]};
    c.positive = j.at("positive").get<int>();
    if (c.positive != 0 && c.positive != 1) return InvalidInput(where + ": positive must be 0 or 1");
    return c;
  } catch (const json::exception& e) {
    return InvalidInput(fmt::format("{}: {}", where, e.what()));
  }
}

}  // namespace

std::string ModelToJson(const attention::CascadeModel& m, const attention::AnalysisOptions& o,
                        size_t n_cases_fitted) {
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["method"] = m.method;
  j["n_cases_fitted"] = n_cases_fitted;
  if (m.method == "heed") {
    j["evidence_threshold"] = m.evidence_threshold;
    j["classifiers"] = {{"scenario", ClassifierToJson(m.scenario)}};
  } else {
    j["classifiers"] = {{"vehicle", ClassifierToJson(m.vehicle)},
                        {"pedestrian", ClassifierToJson(m.pedestrian)},
                        {"attention", ClassifierToJson(m.attention)},
                        {"scenario", ClassifierToJson(m.scenario)}};
  }
  j["options"] = {
      {"head",
       {{"min_confidence", o.head.min_confidence},
        {"hampel_half_window_s", o.head.hampel_half_window_s},
        {"hampel_min_samples", o.head.hampel_min_samples},
        {"hampel_n_sigma", o.head.hampel_n_sigma},
        {"hampel_min_threshold_deg", o.head.hampel_min_threshold_deg},
        {"smoothing_half_window_s", o.head.smoothing_half_window_s},
        {"max_gap_s", o.head.max_gap_s}}},
      {"gaze",
       {{"roi_ahead_m", o.gaze.roi_ahead_m},
        {"roi_side_m", o.gaze.roi_side_m},
        {"roi_half_fov_deg", o.gaze.roi_half_fov_deg},
        {"fv_half_deg", o.gaze.fv_half_deg},
        {"pv_outer_deg", o.gaze.pv_outer_deg},
        {"vehicle_radius_m", o.gaze.vehicle_radius_m},
        {"pedestrian_radius_m", o.gaze.pedestrian_radius_m},
        {"cyclist_radius_m", o.gaze.cyclist_radius_m},
        {"cyclists_as_pedestrians", o.gaze.cyclists_as_pedestrians}}},
      {"eligibility",
       {{"min_detections", o.eligibility.min_detections},
        {"min_head_coverage", o.eligibility.min_head_coverage}}},
      {"kmeans",
       {{"k", o.kmeans.k},
        {"n_init", o.kmeans.n_init},
        {"max_iter", o.kmeans.max_iter},
        {"seed", o.kmeans.seed}}},
      {"evidence",
       {{"min_dwell_s", o.evidence.min_dwell_s},
        {"pv_weight", o.evidence.pv_weight},
        {"min_track_detections", o.evidence.min_track_detections},
        {"head_down_pitch_deg", o.evidence.head_down_pitch_deg},
        {"hold_range_deg", o.evidence.hold_range_deg},
        {"hold_s", o.evidence.hold_s},
        {"hold_forward_deg", o.evidence.hold_forward_deg},
        {"incidental_weight", o.evidence.incidental_weight},
        {"regular_threshold", o.evidence.regular_threshold}}}};
  return j.dump(2) + "\n";
}

namespace {
Result<attention::CascadeModel> ModelFromJsonUnguarded(const std::string& text,
                                                       const std::string& path) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    return InvalidInput(fmt::format("{}: malformed JSON at byte {}", path, e.byte));
  }
  if (!j.is_object() || j.value("format", "") != kFormat) {
    return InvalidInput(fmt::format("{}: not a heed model (key 'format' is not '{}')", path, kFormat));
  }
  if (j.value("version", 0) != kVersion) {
    return InvalidInput(fmt::format("{}: key 'version': unsupported model version", path));
  }
  if (!j.contains("classifiers") || !j["classifiers"].is_object()) {
    return InvalidInput(fmt::format("{}: missing key 'classifiers'", path));
  }
  const auto& cs = j["classifiers"];
  attention::CascadeModel m;
  m.method = j.value("method", "paper");
  if (m.method != "paper" && m.method != "heed") {
    return InvalidInput(fmt::format("{}: key 'method': '{}' is neither 'paper' nor 'heed'", path,
                                    m.method));
  }
  if (m.method == "heed") {
    if (!j.contains("evidence_threshold") || !j["evidence_threshold"].is_number()) {
      return InvalidInput(fmt::format("{}: missing key 'evidence_threshold'", path));
    }
    m.evidence_threshold = j["evidence_threshold"].get<double>();
    if (!cs.contains("scenario")) {
      return InvalidInput(fmt::format("{}: missing key 'classifiers.scenario'", path));
    }
    auto c = ClassifierFromJson(cs["scenario"], "scenario", 1, path);
    if (!c) return c.status();
    m.scenario = std::move(*c);
    return m;
  }
  struct Part {
    const char* name;
    size_t dim;
    attention::BinaryClassifier* dst;
  };
  for (const Part& p : {Part{"vehicle", 2, &m.vehicle}, Part{"pedestrian", 2, &m.pedestrian},
                        Part{"attention", 2, &m.attention}, Part{"scenario", 1, &m.scenario}}) {
    if (!cs.contains(p.name)) {
      return InvalidInput(fmt::format("{}: missing key 'classifiers.{}'", path, p.name));
    }
    auto c = ClassifierFromJson(cs[p.name], p.name, p.dim, path);
    if (!c) return c.status();
    *p.dst = std::move(*c);
  }
  return m;
}

}  // namespace

Result<attention::CascadeModel> ModelFromJson(const std::string& text, const std::string& path) {
  // A value of the wrong type where a key is read (`"version": "x"`, `"type": 3`) throws
  // nlohmann::json::type_error: bad input, not a crash.
  try {
    return ModelFromJsonUnguarded(text, path);
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(fmt::format("{}: malformed model: {}", path, e.what()));
  }
}

Result<attention::CascadeModel> ReadModelJson(const std::string& path) {
  auto text = ReadConfigFile(path, "model", ConfigSyntax::kJson);  // size-capped
  if (!text) return text.status();
  return ModelFromJson(*text, path);
}

}  // namespace heed::io
