// Angles (docs/method.md M1): radians inside the code, degrees in files.
#pragma once

#include <cmath>
#include <numbers>

namespace heed {

constexpr double kPi = std::numbers::pi;

constexpr double DegToRad(double deg) { return deg * (kPi / 180.0); }
constexpr double RadToDeg(double rad) { return rad * (180.0 / kPi); }

// Maps an angle in radians to [-pi, pi).
inline double WrapRad(double a) {
  double w = std::fmod(a + kPi, 2.0 * kPi);
  if (w < 0.0) w += 2.0 * kPi;
  // fmod can return exactly 2*pi after the addition above through rounding.
  if (w >= 2.0 * kPi) w -= 2.0 * kPi;
  return w - kPi;
}

// Maps an angle in degrees to [-180, 180).
inline double WrapDeg(double a) {
  double w = std::fmod(a + 180.0, 360.0);
  if (w < 0.0) w += 360.0;
  if (w >= 360.0) w -= 360.0;
  return w - 180.0;
}

// Signed smallest difference a - b, in [-pi, pi).
inline double AngleDiffRad(double a, double b) { return WrapRad(a - b); }

}  // namespace heed
