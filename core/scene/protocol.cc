#include "core/scene/protocol.h"

#include <algorithm>
#include <cmath>

namespace dem {

double FillSurfaceHeight(double fill) {
  // The cap of height h (from the bottom, radius 1) holds h^2 (3 - h) / 4 of the sphere: increasing
  // in h on [0, 2], so bisection finds it to double precision in 60 halvings.
  const double f = std::clamp(fill, 0.0, 1.0);
  double lo = 0.0, hi = 2.0;
  for (int i = 0; i < 60; ++i) {
    const double h = 0.5 * (lo + hi);
    (h * h * (3.0 - h) / 4.0 < f ? lo : hi) = h;
  }
  return 0.5 * (lo + hi) - 1.0;
}

double EstimatedCirculationTime(const SimConfig& config) {
  const double arc = 2.0 * std::acos(std::clamp(-FillSurfaceHeight(config.fill), -1.0, 1.0));
  return kCirculationFactor * arc / config.omega();
}

namespace {
double EstimatedCirculationRevolutions(const SimConfig& config) {
  return EstimatedCirculationTime(config) * config.omega() / (2.0 * kPi);
}
}  // namespace

double DefaultWarmupRevolutions(const SimConfig& config) {
  return std::max(kMinWarmupRevolutions,
                  kWarmupCirculations * EstimatedCirculationRevolutions(config));
}

double DefaultSampleRevolutions(const SimConfig& config) {
  if (!config.outputs.band) return kMinSampleRevolutions;
  return std::max(kMinSampleRevolutions, kBandWindowMargin * config.outputs.band_circulations *
                                             EstimatedCirculationRevolutions(config));
}

}  // namespace dem
