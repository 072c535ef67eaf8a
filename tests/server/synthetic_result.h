// Result outputs of recognisable numbers for the writer's tests (their computation is tested in
// tests/core): particles and fields, the observables, the band.
#pragma once

#include <string>

#include "core/run/run_simulation.h"
#include "dem/v1/dem.pb.h"
#include "server/result_writer.h"
#include "server/spec_validation.h"

namespace dem::testing {

inline RunOutput SyntheticOutput(int n) {
  RunOutput out;
  out.particle_count = n;
  out.wall_particle_count = 7;
  out.steps = 1234;
  out.simulated_time_s = 0.5;
  out.wall_time_s = 2.0;
  out.particle_steps_per_second = 617.0 * n;
  out.max_overlap_ratio = 0.012;
  out.kinetic_energy_j = 3.5e-4;
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      out.position.push_back(0.001 * i + a);
      out.velocity.push_back(-0.01 * i - a);
      out.angular_velocity.push_back(0.0);
    }
    out.diameter.push_back(0.004 + 1e-6 * i);
    out.particle_id.push_back(i);
  }
  MeanFields& f = out.fields;
  f.nx = 4;
  f.ny = 3;
  f.nz = 2;
  f.spacing = 0.01;
  f.origin[0] = -0.015;
  f.origin[1] = -0.01;
  f.origin[2] = -0.005;
  f.window_start_s = 1.0;
  f.window_end_s = 2.0;
  const int cells = f.nx * f.ny * f.nz;
  for (int c = 0; c < cells; ++c) {
    f.compacity.push_back(0.01 * c);
    f.samples.push_back(c);
    f.valid.push_back(c % 2);
    for (int a = 0; a < 3; ++a) f.velocity.push_back(c + 0.1 * a);
  }
  return out;
}

// Observables with recognisable numbers (their computation is tested in tests/core).
inline void AddObservables(RunOutput& out) {
  Observables& o = out.observables;
  o.computed = true;
  o.bulk.angle.angle_deg = 27.5;
  o.bulk.angle.z0_m = -0.011;
  o.bulk.angle.fit_points = 3;
  o.bulk.angle.profile.coordinate_m = {-0.01, 0.0, 0.01};
  o.bulk.angle.profile.z_m = {-0.016, -0.011, 0.0 / 0.0};
  o.bulk.surface_speed.speed_m_s = 0.21;
  o.bulk.flowing_layer.centre_thickness_m = 0.012;
  for (double y : {0.035, 0.0, -0.035}) {
    Topography t;
    t.plane_y_m = y;
    t.x_m = {-0.01, 0.0, 0.01, 0.02};
    t.surface_z_m = {0.001 + y, 0.002 + y, 0.003 + y, 0.0 / 0.0};
    t.lower_z_m = {-0.01, -0.011, -0.012, -0.013};
    o.bulk.flowing_layer.planes.push_back(t);
  }
  o.streamwise.angle_deg = 27.5;
  o.streamwise.depth_m = 0.002;
  o.streamwise.x_m = {-0.01, 0.0, 0.01};
  o.streamwise.z_m = {-0.013, -0.013, -0.013};
  o.streamwise.streamwise_m_s = {0.1, 0.2, 0.15};
  o.streamwise.velocity_m_s = {Eigen::Vector3d(0, -0.1, 0), Eigen::Vector3d(0, -0.2, 0),
                               Eigen::Vector3d(0, -0.15, 0)};
  o.trajectory_height_m = 0.002;
  for (int k = 0; k < 2; ++k) {
    Trajectory t;
    t.start = Eigen::Vector3d(-0.03 + 0.01 * k, 0.0, -0.06);
    for (int i = 0; i < 5 + k; ++i) {
      t.path.push_back(t.start + Eigen::Vector3d(0.001 * i, 0.01 * i, 0));
      t.time_s.push_back(0.25 * i);
    }
    t.end = k == 0 ? TrajectoryEnd::kCirculated : TrajectoryEnd::kLeftField;
    if (k == 0) {
      t.displacement_m = 0.004;
      t.drift_m = -0.0005;
      t.circulation_time_s = 3.25;
    }
    o.trajectories.push_back(t);
  }
  o.wall_profiles_computed = true;
  o.near_wall_snapshots = 64;
  for (WallLineResult* w : {&o.wall_a, &o.wall_b, &o.wall_c}) {
    w->profile.distance_m = {0.0, 0.002, 0.004};
    w->profile.velocity_m_s = {0.0 / 0.0, 0.05, 0.07};
    w->profile.slip.slip_m_s = 0.03;
    w->profile.line.wall_point = Eigen::Vector3d(-0.05, 0.02, -0.03);
  }
  o.wall_c.profile.angle_deg = 45.0;
  o.wall_c.particle_slip.slip_m_s = 0.025;
  o.wall_c.particle_slip.count = 17;
  o.recirculation_computed = true;
  o.recirculation.time_s = 2.75;
  o.recirculation.time_se_s = 0.02;
  o.recirculation.particles = 99;
  o.recirculation.entries = 150;
  o.recirculation.particles_entered = 90;
  o.recirculation.window_s = 4.125;
  o.recirculation.complete_trips_time_s = 2.25;
  o.recirculation.complete_trips_particles = 60;
}

// Writes `out` as the result of `spec` (validated with the default limits); false if either fails.
inline bool WriteFor(const std::string& path, const v1::JobSpec& spec, const RunOutput& out) {
  auto config = SpecToConfig(spec, ServerLimits{});
  return config.ok() && WriteResultFile(path, EffectiveSpec(*config, spec), *config, out).ok();
}

// A band of recognisable numbers on a 4 x 3 (x, z) grid.
inline void AddBand(RunOutput& out) {
  Observables& o = out.observables;
  o.band_computed = true;
  BandDeformation& b = o.band;
  b.nx = 4;
  b.nz = 3;
  b.origin[0] = -0.015;
  b.origin[1] = -0.02;
  b.spacing = 0.01;
  for (int c = 0; c < b.nx * b.nz; ++c) {
    b.initial_compacity.push_back(0.05f * c);
    b.compacity.push_back(0.5f - 0.03f * c);
  }
  b.x_min_m = -0.04;
  b.x_max_m = -0.03;
  b.slab_half_width_m = 0.006;
  b.tagged_particles = 321;
  b.tag_time_s = 1.25;
  b.initial_time_s = 1.3;
  b.time_s = 5.45;
  b.interval_s = 0.1;
  b.snapshots = 43;
  b.circulations_requested = 2;
  b.circulations = 2.0;
  b.circulation_time_s = 2.1;
}

}  // namespace dem::testing
