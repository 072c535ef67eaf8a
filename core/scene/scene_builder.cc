#include "core/scene/scene_builder.h"

#include <algorithm>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "core/engine/rough_wall.h"
#include "core/engine/skin_policy.h"
#include "core/scene/bed_placement.h"
#include "core/scene/rough_wall_generator.h"
#include "core/scene/wall_holes.h"

namespace dem {

Species SpeciesOf(const SimConfig& config) {
  Species species;
  species.density = config.density;
  species.restitution = config.restitution;
  species.collision_time = config.collision_time;
  species.friction = config.friction;
  species.wall_friction = config.wall_friction;
  return species;
}

double SetRoughWallAndShell(World& world, std::shared_ptr<const RoughWall> wall,
                            double tumbler_radius) {
  // The wall spheres are glued to the tumbler's shell, which they touch at R + d_w: that shell
  // holds a bed particle which a vacancy of the monolayer lets through (the layer alone has
  // nothing behind it, and such a particle would leave the tumbler).
  const double shell = tumbler_radius + wall->diameter();
  world.SetRoughWall(std::move(wall), tumbler_radius);
  world.SetSmoothWall(shell);
  return shell;
}

StatusOr<Scene> BuildScene(const SimConfig& config, int threads,
                           const std::function<bool()>& stop) {
  const auto stopped = [&] { return stop && stop(); };
  const Status cancelled = Cancelled("cancelled during the set-up");
  Scene scene;
  scene.bed_particles = BedParticleCount(config);
  StatusOr<BedPlacement> placement = PlaceBed(config, scene.bed_particles, stop);
  if (stopped()) return cancelled;
  if (!placement.ok()) return placement.status();
  scene.region_height = placement->region_height;
  scene.lattice_placement = placement->lattice;
  scene.species = SpeciesOf(config);
  scene.d_max = (1.0 + config.polydispersity) * config.d;
  scene.d_min = placement->diameter.empty()
                    ? 0.0
                    : *std::min_element(placement->diameter.begin(), placement->diameter.end());
  scene.skin = kSkinFraction * scene.d_max;

  WorldConfig wc;
  wc.species = scene.species;
  wc.dt = config.dt();
  wc.gravity = Vec3(0.0, 0.0, -kGravity);
  wc.skin = scene.skin;
  wc.adaptive_skin = true;
  wc.threads = threads;
  scene.world = std::make_unique<World>(wc);
  World& world = *scene.world;
  for (size_t k = 0; k < placement->position.size(); ++k) {
    world.AddParticle(placement->position[k], Vec3::Zero(), placement->diameter[k]);
  }
  if (config.roughness > 0.0) {
    const double dw = config.roughness;
    // The wall's own seed stream: changing the wall does not change the bed placement.
    std::vector<Vec3> centres;
    try {
      centres = GenerateRoughWallCentres(config.tumbler_radius + 0.5 * dw, dw,
                                         config.seed ^ 0x9E3779B97F4A7C15ull, stop);
    } catch (const std::exception& e) {
      return InvalidArgument(std::string("roughness: ") + e.what());
    }
    if (stopped()) return cancelled;
    // The grid's cell fits the widest skin the list may choose.
    auto wall = std::make_shared<RoughWall>(std::move(centres), dw,
                                            SkinPolicy::WidestWallReach(scene.d_max, dw));
    scene.wall_hole = LargestWallHole(*wall, config.tumbler_radius + 0.5 * dw);
    if (stopped()) return cancelled;
    scene.backing_shell_radius = SetRoughWallAndShell(world, wall, config.tumbler_radius);
  } else {
    world.SetSmoothWall(config.tumbler_radius);
  }
  return scene;
}

}  // namespace dem
