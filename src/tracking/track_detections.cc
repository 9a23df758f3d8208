#include "heed/tracking/track_detections.h"

#include <cmath>
#include <map>
#include <memory>
#include <utility>

#include "heed/tracking/gmphd.h"

namespace heed::tracking {

TrackedDetections TrackDetections(const std::vector<Detection>& rows,
                                  const std::vector<EgoPose>& ego, const TrackerConfig& config) {
  std::vector<GmPhdFilter> filters;
  for (const TrackClassOptions& c : config.classes) {
    filters.emplace_back(c.ToFilterOptions(), std::make_shared<ConstantVelocity>(c.sigma_a_mps2),
                         std::make_shared<AdaptiveBirth>(c.birth_weight, c.birth_pos_sd_m,
                                                         c.birth_vel_sd_mps));
  }
  static constexpr ObjectClass kClasses[3] = {ObjectClass::kVehicle, ObjectClass::kPedestrian,
                                              ObjectClass::kCyclist};
  TrackedDetections out;
  std::map<std::pair<int, uint64_t>, int64_t> ids;
  double prev_t = kNaN;
  for (size_t i = 0; i < rows.size();) {
    const double t = rows[i].t;
    const EgoPose pose = InterpolateEgo(ego, t);
    std::vector<Vec2> z[3];
    for (; i < rows.size() && rows[i].t == t; ++i) {
      const Detection& r = rows[i];
      const int k = static_cast<int>(r.cls);
      if (k > 2) continue;
      const heed::Vec2 p = MapFromVehicle(pose, {r.x_m, r.y_m});
      z[k].emplace_back(p.x, p.y);
    }
    const double dt = std::isnan(prev_t) ? 0.1 : t - prev_t;
    prev_t = t;
    ++out.scans;
    for (int k = 0; k < 3; ++k) {
      const auto st = filters[static_cast<size_t>(k)].Step(z[k], dt);
      for (const auto& x : st.states) {
        const auto key = std::make_pair(k, x.label);
        auto it = ids.find(key);
        if (it == ids.end()) it = ids.emplace(key, static_cast<int64_t>(ids.size())).first;
        Detection d;
        d.t = t;
        d.id = it->second;
        d.cls = kClasses[k];
        const heed::Vec2 v = VehicleFromMap(pose, {x.m(0), x.m(1)});
        d.x_m = v.x;
        d.y_m = v.y;
        out.states.push_back(d);
      }
    }
  }
  out.track_ids = ids.size();
  return out;
}

}  // namespace heed::tracking
