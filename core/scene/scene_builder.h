// Builds the World of one job from its configuration: N = BedParticleCount spheres placed at random
// and at rest (core/scene/bed_placement.h), the species of SPEC "Material", and the smooth or rough
// wall of SPEC "Walls". The run protocol (core/run/) then settles and rotates it.
#pragma once

#include <functional>

#include <cstdint>
#include <memory>

#include "common/status.h"
#include "core/engine/species.h"
#include "core/engine/world.h"
#include "core/scene/sim_config.h"
#include "core/scene/wall_holes.h"

namespace dem {

// The first list build's Verlet skin as a fraction of the largest diameter; later builds choose
// theirs from the step (core/engine/skin_policy.h).
constexpr double kSkinFraction = 0.2;

struct Scene {
  std::unique_ptr<World> world;
  Species species;
  int64_t bed_particles = 0;
  double d_max = 0.0;          // largest diameter of the size distribution, m
  double d_min = 0.0;          // smallest diameter placed, m (the one a wall hole would pass)
  double skin = 0.0;           // Verlet skin of the first list build, m
  double region_height = 0.0;  // height of the placement region, m (settling waits its free fall)
  // The bed went on the face-centred cubic lattice: random placement could not fit it
  // (core/scene/bed_placement.h). Reported in /summary; a lattice bed settles differently.
  bool lattice_placement = false;
  // Rough walls only: the smooth shell behind the wall spheres (R + d_w), and the widest hole of
  // their layer (core/scene/wall_holes.h).
  double backing_shell_radius = 0.0;
  WallHole wall_hole;
};

// The particle-particle and particle-wall parameters of the job.
Species SpeciesOf(const SimConfig& config);

// The rough wall of the SPEC (spheres whose inner surfaces are at `tumbler_radius`) and, behind it,
// the shell they are glued to: a smooth sphere at R + d_w turning with them. Returns its radius.
double SetRoughWallAndShell(World& world, std::shared_ptr<const RoughWall> wall,
                            double tumbler_radius);

// `threads`: the World's thread count (the run protocol chooses it). Errors: InvalidArgument when
// the bed cannot be placed or the rough wall not generated (only for configs that bypassed
// validation).
// `stop` is polled during the set-up (placement, wall generation): a large tumbler's set-up takes
// tens of seconds, and a cancelled job must not wait for it. Cancelled when it turned true.
StatusOr<Scene> BuildScene(const SimConfig& config, int threads,
                           const std::function<bool()>& stop = {});

}  // namespace dem
