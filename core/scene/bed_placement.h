// Initial state of a job (SPEC "Protocol"): N = BedParticleCount(config) spheres, diameters uniform
// in
// [(1-p) d, (1+p) d], placed at random without overlap, at rest, in the lower part of the tumbler,
// from where they settle under gravity.
#pragma once

#include <functional>

#include <cstdint>
#include <random>
#include <vector>

#include "common/status.h"
#include "core/engine/particles.h"
#include "core/scene/sim_config.h"

namespace dem {

// Uniform double in [0, 1) from the top 53 bits: std::uniform_real_distribution's output is
// implementation-defined, and the initial state must be the same on every build.
inline double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

struct BedPlacement {
  std::vector<Vec3> position;
  std::vector<double> diameter;
  double region_top_z = 0.0;   // highest allowed centre height of the placement region, m
  double region_height = 0.0;  // from the bottom of the tumbler to region_top_z, m
  bool lattice = false;        // true if random placement could not fit them and a lattice was used
};

// Random sequential addition in the spherical cap (inside R - r_i) whose volume holds the solid
// volume at a loose packing of 0.3, overlap checks on a cell grid (O(1) per try, so 500k particles
// take about a second). If the cap cannot take them (fills above ~0.5), it grows up to the whole
// sphere, and failing that the particles go on a face-centred cubic lattice from the bottom up.
// Deterministic for a seed. Errors: InvalidArgument when even the lattice cannot hold N particles.
// `stop` is polled every few thousand particles (Cancelled when it turns true).
StatusOr<BedPlacement> PlaceBed(const SimConfig& config, int64_t count,
                                const std::function<bool()>& stop = {});

}  // namespace dem
