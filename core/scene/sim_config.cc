#include "core/scene/sim_config.h"

#include <cmath>

#include "core/scene/rough_wall_generator.h"

namespace dem {

int64_t BedParticleCount(const SimConfig& c) {
  // Mean of D^3 for D uniform in [a, b]: (b^4 - a^4) / (4 (b - a)); equals d^3 when p = 0.
  const double a = (1.0 - c.polydispersity) * c.d;
  const double b = (1.0 + c.polydispersity) * c.d;
  const double mean_d3 =
      (b > a) ? (b * b * b * b - a * a * a * a) / (4.0 * (b - a)) : c.d * c.d * c.d;
  const double mean_volume = kPi / 6.0 * mean_d3;
  const double r = c.tumbler_radius;
  return std::llround(c.fill * (4.0 / 3.0) * kPi * r * r * r * c.packing / mean_volume);
}

int64_t EstimatedWallParticleCount(const SimConfig& c) {
  if (c.roughness <= 0.0) return 0;
  // The hexagonal count bounds any layer at that spacing from above (the generator gives 93-96% of
  // it), so a job sized with it at submission never turns out larger.
  return static_cast<int64_t>(
      std::ceil(HexagonalWallCount(c.tumbler_radius + 0.5 * c.roughness, c.roughness)));
}

}  // namespace dem
