#include "core/scene/fidelity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace dem {
namespace {

std::string Fmt(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}

// Rounded down to two significant digits, so that the suggested value itself passes the check.
double FloorTwoDigits(double x) {
  const double scale = std::pow(10.0, std::floor(std::log10(x)) - 1.0);
  return std::floor(x / scale) * scale;
}

}  // namespace

NumericalSetting PresetSetting(FidelityPreset preset) {
  switch (preset) {
    case FidelityPreset::kReference: return {1e-4, 50.0};
    // From bench/fidelity_sweep.py (bench/RESULTS.md, "Run time against error"): at equal cost, a
    // coarser step at the same stiffness moved the observables less than softer contacts.
    case FidelityPreset::kBalanced: return {1e-4, 10.0};
    case FidelityPreset::kFast: return {5e-4, 10.0};
  }
  return {};
}

NumericalSetting PresetSetting(FidelityPreset preset, const SimConfig& scene) {
  NumericalSetting s = PresetSetting(preset);
  s.collision_time = std::min(s.collision_time, FloorTwoDigits(MaxStableCollisionTime(scene)));
  return s;
}

const char* PresetName(FidelityPreset preset) {
  switch (preset) {
    case FidelityPreset::kReference: return "reference";
    case FidelityPreset::kBalanced: return "balanced";
    case FidelityPreset::kFast: return "fast";
  }
  return "?";
}

double MaxImpactSpeed(const SimConfig& c) {
  return std::sqrt(2.0 * kGravity * 2.0 * c.tumbler_radius) + c.omega() * c.tumbler_radius;
}

double MaxStableCollisionTime(const SimConfig& c) {
  const double d_min = (1.0 - c.polydispersity) * c.d;
  return kMaxPeakOverlap * kPi * d_min / MaxImpactSpeed(c);
}

Status CheckFidelity(const SimConfig& c) {
  if (c.dt_fraction < kMinStepsPerContact) {
    return InvalidArgument(
        "dt_fraction = " + Fmt(c.dt_fraction) + " resolves a collision by fewer than " +
        Fmt(kMinStepsPerContact) +
        " steps: the restitution drifts (up to e = 0.896 instead of 0.87 at 10 steps, above 1 "
        "below 4, so collisions create energy); nearest stable setting: dt_fraction = " +
        Fmt(kMinStepsPerContact));
  }
  const double tc_max = MaxStableCollisionTime(c);
  if (c.collision_time > tc_max) {
    const double d_min = (1.0 - c.polydispersity) * c.d;
    const double overlap = MaxImpactSpeed(c) * c.collision_time / (kPi * d_min);
    return InvalidArgument(
        "collision_time = " + Fmt(c.collision_time) + " s is too soft for d = " + Fmt(c.d) +
        " m: an impact at " + Fmt(MaxImpactSpeed(c)) +
        " m/s (a fall across the tumbler plus the "
        "wall speed) would overlap " +
        Fmt(overlap) + " diameters, above the " + Fmt(kMaxPeakOverlap) +
        " allowed; nearest stable setting: collision_time = " + Fmt(FloorTwoDigits(tc_max)) + " s");
  }
  return Status::Ok();
}

}  // namespace dem
