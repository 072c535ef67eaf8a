#include "core/run/run_log.h"

#include <spdlog/spdlog.h>

namespace dem {

void LogJobStart(const SimConfig& config, const Scene& scene) {
  const World& world = *scene.world;
  spdlog::info(
      "dem job: N={} wall_particles={} d={} R={} fill={} rpm={} | kn_nominal={:.6g} N/m "
      "gamma_n={:.6g} 1/s dt={:.6g} s (tc/{}) ks/kn={:.4f} skin={:.3g} m (first list; then from "
      "the step) threads={}",
      scene.bed_particles, world.wall_particle_count(), config.d, config.tumbler_radius,
      config.fill, config.rpm, NominalStiffness(scene.species, config.d),
      DampingRate(scene.species), config.dt(), config.dt_fraction,
      scene.species.tangential_stiffness_ratio, scene.skin, world.threads());
  if (world.rough_wall() == nullptr) return;
  const double smallest = scene.d_min;
  spdlog::info(
      "dem job: rough wall d_w={} backed by a shell at {:.6g} m; its widest hole lets through "
      "{:.3g} m against the smallest bed particle {:.3g} m ({})",
      config.roughness, scene.backing_shell_radius, scene.wall_hole.passing_diameter, smallest,
      scene.wall_hole.passing_diameter >= smallest ? "such particles pass, the shell holds them"
                                                   : "none passes");
}

void LogProbe(const SimConfig& config, const ProbedCollision& probe) {
  spdlog::info(
      "dem job: a head-on collision at this dt rebounds with e = {:.4f} (largest {:.4f}; "
      "restitution {}) after {:.4f} tc",
      probe.restitution, probe.max_restitution, config.restitution,
      probe.duration_s / config.collision_time);
}

void LogJobEnd(const RunOutput& out) {
  spdlog::info(
      "dem job: done, {} steps, {:.3g} s wall, {:.3g} particle-steps/s (sampling), "
      "max overlap ratio {:.3g}, {} list builds (every {:.1f} steps; skin {:.3g} m at the end)",
      out.steps, out.wall_time_s, out.particle_steps_per_second, out.max_overlap_ratio,
      out.list_builds, out.list_builds > 0 ? static_cast<double>(out.steps) / out.list_builds : 0.0,
      out.final_skin_m);
  const Observables& ob = out.observables;
  spdlog::info(
      "dem job: angle of repose {:.3g} deg, surface speed {:.3g} m/s, flowing layer "
      "{:.3g} m at the centre, recirculation {:.4g} +- {:.2g} s ({} entries of {} particles in "
      "{:.3g} s; complete trips only: {:.4g} s, {} particles), {} trajectories",
      ob.angle_of_repose_deg(), ob.surface_speed_m_s(), ob.flowing_layer_thickness_m(),
      ob.recirculation_time_s(), ob.recirculation.time_se_s, ob.recirculation.entries,
      ob.recirculation.particles, ob.recirculation.window_s, ob.recirculation.complete_trips_time_s,
      ob.recirculation.complete_trips_particles, ob.trajectories.size());
  if (!ob.band_computed) return;
  const BandDeformation& b = ob.band;
  spdlog::info(
      "dem job: band [{:.4g}, {:.4g}] m, {} particles tagged at t = {:.4g} s, shown at "
      "t = {:.4g} s after {:.3g} circulations (asked {}, T = {:.3g} s), {} snapshots of "
      "{:.3g} s, slab |y| <= {:.3g} m",
      b.x_min_m, b.x_max_m, b.tagged_particles, b.tag_time_s, b.time_s, b.circulations,
      b.circulations_requested, b.circulation_time_s, b.snapshots, b.interval_s,
      b.slab_half_width_m);
}

}  // namespace dem
