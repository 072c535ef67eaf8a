// End-to-end RunSimulation on a small scene: counts, finite state inside the tumbler, outputs
// filled, cancellation, and the stability guard on a time step that is far too coarse.
#include "core/run/run_simulation.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "core/scene/rough_wall_generator.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

SimConfig SmallScene() {
  SimConfig c;
  c.tumbler_radius = 0.07;
  c.d = 0.008;
  c.fill = 0.1;
  c.settle_time = 0.1;
  c.warmup_revolutions = 0.01;
  c.sample_revolutions = 0.01;
  c.threads = 2;
  c.outputs.frame_interval = 0.01;
  return c;
}

class CountingObserver : public RunObserver {
 public:
  void OnProgress(const RunProgress& p) override {
    ++progress;
    last = p;
  }
  void OnFrame(const FieldFrame& f) override {
    ++frames;
    last_frame = f;
  }
  bool StopRequested() override { return stop_after >= 0 && ++polls > stop_after; }
  int progress = 0, frames = 0, polls = 0, stop_after = -1;
  RunProgress last;
  FieldFrame last_frame;
};

// Equal, or both NaN.
bool Same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

TEST(RunSimulationTest, SmallSceneProducesConsistentOutput) {
  const SimConfig c = SmallScene();
  CountingObserver obs;
  StatusOr<RunOutput> r = RunSimulation(c, &obs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const RunOutput& o = *r;
  EXPECT_EQ(o.particle_count, BedParticleCount(c));
  EXPECT_EQ(o.position.size(), 3u * o.particle_count);
  EXPECT_EQ(o.diameter.size(), static_cast<size_t>(o.particle_count));
  for (int64_t i = 0; i < o.particle_count; ++i) {
    const double x = o.position[3 * i], y = o.position[3 * i + 1], z = o.position[3 * i + 2];
    ASSERT_TRUE(std::isfinite(x) && std::isfinite(y) && std::isfinite(z));
    EXPECT_LT(std::sqrt(x * x + y * y + z * z), c.tumbler_radius);
    EXPECT_GE(o.diameter[i], 0.95 * c.d);
    EXPECT_LE(o.diameter[i], 1.05 * c.d);
  }
  EXPECT_GT(o.steps, 0);
  EXPECT_NEAR(o.dt, 2e-6, 1e-18);
  EXPECT_GT(o.kn_nominal, 0.0);
  EXPECT_NEAR(o.gamma_n, -std::log(0.87) / 1e-4, 1e-9);
  EXPECT_GT(o.max_overlap_ratio, 0.0);
  EXPECT_LT(o.max_overlap_ratio, 0.05);
  // tc/50 resolves the collision: the probe rebounds with the material's e after tc.
  EXPECT_NEAR(o.numerical_restitution, 0.87, 0.005);
  EXPECT_NEAR(o.numerical_collision_time_s, 1e-4, 2e-6);
  // Every centre stayed inside the wall (within a contact overlap); the rotating energy peaked
  // above the window's mean but within the same order.
  EXPECT_LT(o.max_centre_radius_m, c.tumbler_radius - 0.5 * 0.95 * c.d + 0.05 * c.d);
  EXPECT_GT(o.max_centre_radius_m, 0.5 * c.tumbler_radius);
  EXPECT_GE(o.max_kinetic_energy_j, 0.5 * o.kinetic_energy_j);
  EXPECT_LT(o.max_kinetic_energy_j, 20.0 * o.kinetic_energy_j);
  EXPECT_GT(o.settle_time_s, 0.0);
  EXPECT_LE(o.settle_time_s, c.settle_time + 1e-9);
  EXPECT_FALSE(o.lattice_placement);
  EXPECT_GT(o.particle_steps_per_second, 0.0);
  EXPECT_GT(o.kinetic_energy_j, 0.0);
  EXPECT_EQ(o.threads, 1);  // 321 particles: one thread per 2,000 at most
  EXPECT_EQ(o.wall_particle_count, 0);
  EXPECT_GT(obs.progress, 0);
  EXPECT_GT(obs.frames, 0);
  ASSERT_GT(o.fields.nx, 0);
  int64_t total = 0;
  for (int64_t s : o.fields.samples) total += s;
  EXPECT_GT(total, 0);

  // The observables asked for by default, and a last frame at the window's end that shows them.
  const Observables& ob = o.observables;
  EXPECT_TRUE(ob.computed);
  EXPECT_EQ(ob.trajectories.size(), c.outputs.trajectory_seeds_x.size());
  EXPECT_EQ(ob.bulk.flowing_layer.planes.size(), 3u);
  EXPECT_TRUE(ob.wall_profiles_computed);
  EXPECT_GT(ob.near_wall_snapshots, 0);
  EXPECT_LE(ob.near_wall_snapshots, 64);
  EXPECT_TRUE(ob.recirculation_computed);
  // The band: tagged at the window's first sample, on the mean-field grid's x and z cells.
  ASSERT_TRUE(ob.band_computed);
  EXPECT_GT(ob.band.tagged_particles, 0);
  EXPECT_LT(ob.band.tagged_particles, o.particle_count);
  EXPECT_EQ(ob.band.nx, o.fields.nx);
  EXPECT_EQ(ob.band.nz, o.fields.nz);
  EXPECT_DOUBLE_EQ(ob.band.origin[0], o.fields.origin[0]);
  EXPECT_DOUBLE_EQ(ob.band.spacing, o.fields.spacing);
  EXPECT_EQ(ob.band.compacity.size(), static_cast<size_t>(o.fields.nx * o.fields.nz));
  EXPECT_GE(ob.band.tag_time_s, o.fields.window_start_s);
  EXPECT_LE(ob.band.time_s, o.fields.window_end_s);
  EXPECT_DOUBLE_EQ(ob.band.slab_half_width_m, 1.5 * c.d);
  EXPECT_DOUBLE_EQ(obs.last_frame.window_end_s, o.fields.window_end_s);
  EXPECT_TRUE(Same(obs.last_frame.angle_of_repose_deg, ob.angle_of_repose_deg()));
  EXPECT_TRUE(Same(obs.last_frame.flowing_layer_thickness_m, ob.flowing_layer_thickness_m()));
  EXPECT_TRUE(Same(obs.last_frame.surface_speed_m_s, ob.surface_speed_m_s()));
}

// What the protocol could not do as asked is reported (/summary settle_capped and
// bed_lattice_placement): a bed too dense for random placement goes on the lattice, and a settling
// cap shorter than the fall cannot find it at rest.
TEST(RunSimulationTest, SettleCapAndLatticeFallbackAreReported) {
  SimConfig c = SmallScene();
  c.fill = 0.7;           // solid 0.42 of the sphere: more than random placement packs
  c.settle_time = 0.005;  // the bed is still falling
  c.warmup_revolutions = 0.0;
  c.sample_revolutions = 0.002;
  c.outputs.mean_fields = false;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->lattice_placement);
  EXPECT_TRUE(r->settle_capped);
  EXPECT_NEAR(r->settle_time_s, c.settle_time, c.dt());
  // Random placement, and a cap long enough for the rest test to pass first.
  c = SmallScene();
  c.settle_time = 2.0;
  c.warmup_revolutions = 0.0;
  c.sample_revolutions = 0.002;
  c.outputs.mean_fields = false;
  r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_FALSE(r->lattice_placement);
  EXPECT_FALSE(r->settle_capped) << r->settle_time_s;
  EXPECT_LT(r->settle_time_s, c.settle_time);
}

TEST(RunSimulationTest, ObservablesNotAskedForAreNotComputed) {
  SimConfig c = SmallScene();
  c.outputs.trajectories = false;
  c.outputs.topography = false;
  c.outputs.wall_profiles = false;
  c.outputs.recirculation = false;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Observables& ob = r->observables;
  EXPECT_TRUE(ob.computed);  // the angle, speed and thickness come with the mean fields
  EXPECT_TRUE(ob.trajectories.empty());
  EXPECT_TRUE(ob.bulk.flowing_layer.planes.empty());
  EXPECT_FALSE(ob.wall_profiles_computed);
  EXPECT_EQ(ob.near_wall_snapshots, 0);
  EXPECT_FALSE(ob.recirculation_computed);
  EXPECT_TRUE(std::isnan(ob.recirculation_time_s()));
  EXPECT_FALSE(ob.band_computed);  // timed by the recirculation time: not without it

  c.outputs.mean_fields = false;
  r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_FALSE(r->observables.computed);
  EXPECT_TRUE(std::isnan(r->observables.angle_of_repose_deg()));
}

TEST(RunSimulationTest, StopRequestCancels) {
  SimConfig c = SmallScene();
  CountingObserver obs;
  obs.stop_after = 3;
  StatusOr<RunOutput> r = RunSimulation(c, &obs);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
}

TEST(RunSimulationTest, CoarseTimeStepIsAbortedNamingTheStep) {
  SimConfig c = SmallScene();
  c.dt_fraction = 3.0;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kAborted);
  EXPECT_NE(r.status().message().find("step"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("dt_fraction"), std::string::npos);
}

// With the submission-time resolution check switched off (demd run --unchecked-fidelity), the
// collision probe still refuses a step that makes collisions create energy, before the first step;
// a coarse step that still dissipates runs and reports its numerical restitution.
TEST(RunSimulationTest, EnergyCreatingStepIsRefusedEvenUnchecked) {
  SimConfig c = SmallScene();
  c.min_steps_per_contact = 1.0;
  c.dt_fraction = 2.0;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kAborted);
  EXPECT_NE(r.status().message().find("energy-creating contacts"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("at step 0"), std::string::npos) << r.status().message();
  c.dt_fraction = 6.0;
  c.sample_revolutions = 0.01;
  r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT(r->numerical_restitution, 1.0);
  EXPECT_GT(r->numerical_restitution, 0.87 + 0.005);  // coarse steps dissipate less
}

// Sense of rotation (SPEC "Geometry and frame"): the free surface flows from y > 0 to y < 0, so the
// wall drags the bed up on the y > 0 side and the bed's centre of mass moves to y > 0, its surface
// sloping up towards +y.
TEST(RunSimulationTest, BedRisesOnThePositiveYSide) {
  SimConfig c;
  c.tumbler_radius = 0.04;
  c.d = 0.006;
  c.fill = 0.3;
  c.rpm = 30.0;
  c.collision_time = 2e-4;  // softer, fewer steps; the sense of rotation does not depend on it
  c.settle_time = 0.15;
  c.warmup_revolutions = 0.15;
  c.sample_revolutions = 0.01;
  c.threads = 1;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const RunOutput& o = *r;
  double mean_y = 0.0, top_pos = -1.0, top_neg = -1.0;
  for (int64_t i = 0; i < o.particle_count; ++i) {
    const double y = o.position[3 * i + 1], z = o.position[3 * i + 2];
    mean_y += y / static_cast<double>(o.particle_count);
    // Highest particle in bands at y = +-R/3.
    if (std::abs(y - c.tumbler_radius / 3) < c.d) top_pos = std::max(top_pos, z + 1.0);
    if (std::abs(y + c.tumbler_radius / 3) < c.d) top_neg = std::max(top_neg, z + 1.0);
  }
  std::printf("centre of mass y = %.4f m, surface at y = +R/3: %.4f m, at -R/3: %.4f m\n", mean_y,
              top_pos - 1.0, top_neg - 1.0);
  EXPECT_GT(mean_y, 0.05 * c.tumbler_radius);
  EXPECT_GT(top_pos, top_neg + 2.0 * c.d);
}

TEST(RunSimulationTest, RoughWallScene) {
  SimConfig c = SmallScene();
  c.roughness = 0.004;
  c.settle_time = 0.05;
  c.warmup_revolutions = 0.0;
  c.sample_revolutions = 0.005;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const double hex = HexagonalWallCount(c.tumbler_radius + 0.5 * c.roughness, c.roughness);
  EXPECT_GE(static_cast<double>(r->wall_particle_count), 0.9 * hex);
  int touching = 0;
  for (int64_t i = 0; i < r->particle_count; ++i) {
    const double x = r->position[3 * i], y = r->position[3 * i + 1], z = r->position[3 * i + 2];
    const double rho = std::sqrt(x * x + y * y + z * z);
    ASSERT_TRUE(std::isfinite(rho));
    // Between wall spheres a bed particle reaches a little beyond R - r, never beyond R.
    EXPECT_LT(rho, c.tumbler_radius);
    if (rho > c.tumbler_radius - 0.5 * r->diameter[i] - 0.2 * c.roughness) ++touching;
  }
  EXPECT_GT(touching, 10);  // the bed rests on the wall spheres
  EXPECT_LT(r->max_overlap_ratio, 0.05);
}

}  // namespace
}  // namespace dem
