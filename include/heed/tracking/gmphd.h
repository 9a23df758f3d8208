// A Gaussian-mixture PHD filter (Vo & Ma 2006) for 2-D position measurements, built from
// replaceable roles as in Stone Soup: motion model, birth model, spawning, updater (detection
// probability, clutter, gating), mixture reducer (prune / merge / cap) and state extractor.
// Components carry labels through prediction, update and merging, so that extracted states keep
// persistent track ids.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace heed::tracking {

using Vec2 = Eigen::Vector2d;
using Vec4 = Eigen::Vector4d;  // [x, y, vx, vy]
using Mat2 = Eigen::Matrix2d;
using Mat4 = Eigen::Matrix4d;

struct Gaussian {
  double w = 0.0;
  Vec4 m = Vec4::Zero();
  Mat4 P = Mat4::Identity();
  uint64_t label = 0;
};
using Mixture = std::vector<Gaussian>;

// --- Roles ------------------------------------------------------------------------------------

class MotionModel {
 public:
  virtual ~MotionModel() = default;
  virtual Mat4 F(double dt) const = 0;
  virtual Mat4 Q(double dt) const = 0;
};

// Constant velocity with white-noise acceleration of standard deviation sigma_a (m/s^2).
class ConstantVelocity : public MotionModel {
 public:
  explicit ConstantVelocity(double sigma_a) : sigma_a_(sigma_a) {}
  Mat4 F(double dt) const override;
  Mat4 Q(double dt) const override;

 private:
  double sigma_a_;
};

class BirthModel {
 public:
  virtual ~BirthModel() = default;
  // Birth components for the coming scan; `previous` are the previous scan's measurements
  // (for measurement-driven birth).
  virtual Mixture Birth(const std::vector<Vec2>& previous) const = 0;
};

// A fixed Gaussian mixture (Vo & Ma: targets appear at known places).
class FixedBirth : public BirthModel {
 public:
  explicit FixedBirth(Mixture components) : components_(std::move(components)) {}
  Mixture Birth(const std::vector<Vec2>&) const override { return components_; }

 private:
  Mixture components_;
};

// Measurement-driven birth for real data where birth places are unknown: a component at each
// previous measurement, zero velocity, weight `weight` each.
class AdaptiveBirth : public BirthModel {
 public:
  AdaptiveBirth(double weight, double pos_sd_m, double vel_sd_mps)
      : weight_(weight), pos_sd_(pos_sd_m), vel_sd_(vel_sd_mps) {}
  Mixture Birth(const std::vector<Vec2>& previous) const override;

 private:
  double weight_, pos_sd_, vel_sd_;
};

struct SpawnModel {
  double weight = 0.0;  // 0: no spawning
  Mat4 F = Mat4::Identity();
  Vec4 offset = Vec4::Zero();
  Mat4 Q = Mat4::Identity();
};

struct UpdaterOptions {
  double p_detect = 0.98;
  Mat2 R = Mat2::Identity() * 100.0;   // measurement noise covariance (m^2)
  double clutter_intensity = 12.5e-6;  // kappa: expected false measurements per m^2 per scan
  double gate_sigma = 0.0;             // > 0: only measurements within this Mahalanobis distance
  // > 0: detection components whose normalised weight is at or below this are not built (the
  // reducer's pruning would drop them anyway; GmPhdFilter sets it to the prune threshold).
  double min_weight = 0.0;
};

struct ReducerOptions {
  double prune_threshold = 1e-5;
  double merge_threshold = 4.0;  // U: Mahalanobis distance squared
  size_t max_components = 100;
};

struct ExtractorOptions {
  double weight_threshold = 0.5;
};

struct GmPhdOptions {
  double p_survival = 0.99;
  SpawnModel spawn;
  UpdaterOptions update;
  ReducerOptions reduce;
  ExtractorOptions extract;
  std::string Validate() const;
};

// --- The steps, as free functions (each testable alone) ---------------------------------------

Mixture Predict(const Mixture& mix, const MotionModel& motion, double dt, double p_survival,
                const SpawnModel& spawn, uint64_t* next_label);
Mixture Update(const Mixture& predicted, const std::vector<Vec2>& z, const UpdaterOptions& o);
Mixture Reduce(const Mixture& mix, const ReducerOptions& o);

struct TrackState {
  uint64_t label = 0;
  Vec4 m = Vec4::Zero();
  Mat4 P = Mat4::Identity();
  double w = 0.0;
};
// States where the weight reaches the threshold, round(w) of them. When two components carry the
// same label (one target's component updated by two measurements), the lighter one is a
// different target: it is given a new label, in `mix` too, so that it keeps it.
std::vector<TrackState> Extract(Mixture* mix, const ExtractorOptions& o, uint64_t* next_label);

// --- The filter
// -----------------------------------------------------------------------------------

struct StepSummary {
  std::vector<TrackState> states;
  size_t n_components = 0;
  double expected_targets = 0.0;  // sum of weights after update
};

class GmPhdFilter {
 public:
  GmPhdFilter(GmPhdOptions options, std::shared_ptr<const MotionModel> motion,
              std::shared_ptr<const BirthModel> birth);
  // One scan: predict by dt, add births, update with z, reduce, extract.
  StepSummary Step(const std::vector<Vec2>& z, double dt);
  const Mixture& mixture() const { return mix_; }

 private:
  GmPhdOptions options_;
  std::shared_ptr<const MotionModel> motion_;
  std::shared_ptr<const BirthModel> birth_;
  Mixture mix_;
  std::vector<Vec2> previous_z_;
  uint64_t next_label_ = 1;
};

}  // namespace heed::tracking
