#include "heed/tracking/config.h"

#include <yaml-cpp/depthguard.h>  // YAML::DeepRecursion
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <map>

namespace heed::tracking {

std::string TrackClassOptions::Validate() const {
  for (double v : {sigma_a_mps2, birth_weight, birth_pos_sd_m, birth_vel_sd_mps, meas_sd_m,
                   clutter_per_m2, merge_threshold}) {
    if (!(v > 0) || !std::isfinite(v)) return "sizes, noises, weights and rates must be > 0";
  }
  if (!(p_survive > 0 && p_survive <= 1) || !(p_detect > 0 && p_detect < 1)) {
    return "p_survive must be in (0, 1] and p_detect in (0, 1)";
  }
  if (!(gate_sigma >= 0) || !(prune_threshold >= 0) || !(extract_threshold > 0)) {
    return "gate_sigma and prune_threshold must be >= 0, extract_threshold > 0";
  }
  if (max_components < 1) return "max_components must be >= 1";
  return {};
}

GmPhdOptions TrackClassOptions::ToFilterOptions() const {
  GmPhdOptions o;
  o.p_survival = p_survive;
  o.update.p_detect = p_detect;
  o.update.R = Mat2::Identity() * meas_sd_m * meas_sd_m;
  o.update.clutter_intensity = clutter_per_m2;
  o.update.gate_sigma = gate_sigma;
  o.reduce.prune_threshold = prune_threshold;
  o.reduce.merge_threshold = merge_threshold;
  o.reduce.max_components = static_cast<size_t>(max_components);
  o.extract.weight_threshold = extract_threshold;
  return o;
}

TrackerConfig TrackerConfig::Defaults() {
  TrackerConfig c;
  c.classes[0].sigma_a_mps2 = 2.0;  // vehicles
  c.classes[0].birth_vel_sd_mps = 8.0;
  c.classes[1].sigma_a_mps2 = 1.0;  // pedestrians
  c.classes[1].birth_vel_sd_mps = 1.5;
  c.classes[2].sigma_a_mps2 = 2.0;  // cyclists
  c.classes[2].birth_vel_sd_mps = 5.0;
  return c;
}

Result<TrackerConfig> LoadTrackerConfig(const std::string& path,
                                        const ConfigFileOptions& options) {
  if (!std::filesystem::is_regular_file(path)) return IoError(path + ": no such file");
  auto text = ReadConfigFile(path, "tracker config", ConfigSyntax::kYaml, options);
  if (!text) return text.status();
  YAML::Node root;
  try {
    root = YAML::Load(*text);
  } catch (const YAML::DeepRecursion& e) {  // yaml-cpp's own guard; its message says "bad file"
    return InvalidInput(path + ":" + std::to_string(e.mark.line + 1) +
                        ": malformed YAML: nested too deeply (" + std::to_string(e.depth()) +
                        " levels)");
  } catch (const YAML::Exception& e) {
    return InvalidInput(path + ": malformed YAML: " + e.what());
  }
  TrackerConfig c = TrackerConfig::Defaults();
  if (root.IsNull()) return c;
  if (!root.IsMap()) return InvalidInput(path + ": expected a map of classes");
  const std::map<std::string, int> classes = {{"vehicle", 0}, {"pedestrian", 1}, {"cyclist", 2}};
  // A key that is a list, a mapping or null (`[a]: 1`, `~: 1`) cannot be read as a name.
  auto not_a_name = [&path](const YAML::Node& key) {
    return InvalidInput(path + ":" + std::to_string(key.Mark().line + 1) +
                        ": a key must be a plain name, not a list or mapping");
  };
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) return not_a_name(kv.first);
    const std::string cls = kv.first.as<std::string>();
    const auto it = classes.find(cls);
    if (it == classes.end()) {
      return InvalidInput(path + ": key '" + cls +
                          "': unknown class (vehicle, pedestrian, cyclist)");
    }
    if (!kv.second.IsMap()) return InvalidInput(path + ": key '" + cls + "': expected a map");
    TrackClassOptions& o = c.classes[static_cast<size_t>(it->second)];
    std::map<std::string, double*> fields = {{"sigma_a_mps2", &o.sigma_a_mps2},
                                             {"birth_weight", &o.birth_weight},
                                             {"birth_pos_sd_m", &o.birth_pos_sd_m},
                                             {"birth_vel_sd_mps", &o.birth_vel_sd_mps},
                                             {"p_survive", &o.p_survive},
                                             {"p_detect", &o.p_detect},
                                             {"meas_sd_m", &o.meas_sd_m},
                                             {"clutter_per_m2", &o.clutter_per_m2},
                                             {"gate_sigma", &o.gate_sigma},
                                             {"prune_threshold", &o.prune_threshold},
                                             {"merge_threshold", &o.merge_threshold},
                                             {"extract_threshold", &o.extract_threshold}};
    for (const auto& f : kv.second) {
      if (!f.first.IsScalar()) return not_a_name(f.first);
      const std::string key = f.first.as<std::string>();
      const std::string where = path + ": key '" + cls + "." + key + "'";
      try {
        if (key == "max_components") {
          o.max_components = f.second.as<int>();
          continue;
        }
        const auto fi = fields.find(key);
        if (fi == fields.end()) return InvalidInput(where + ": unknown key");
        *fi->second = f.second.as<double>();
      } catch (const YAML::Exception&) {
        return InvalidInput(where + ": expected a number");
      }
    }
    if (std::string e = o.Validate(); !e.empty())
      return InvalidInput(path + ": class '" + cls + "': " + e);
  }
  return c;
}

}  // namespace heed::tracking
