// The physical and numerical inputs of one simulation, in SI units, already validated.
// Built from a dem.v1.JobSpec by server/spec_validation.cc (the only place that checks ranges);
// tests build it directly.
#pragma once

#include <cstdint>
#include <vector>

namespace dem {

struct OutputConfig {
  bool final_particles = true;
  bool mean_fields = true;
  double grid_cell = 0.0;        // m; 0 = 2 d
  double frame_interval = 0.25;  // s of simulated time between streamed frames
  // Observables derived once from the mean fields at the end of sampling
  // (core/analysis/observables.h). The angle of repose, surface speed, centre flowing-layer
  // thickness, equator surface profile and streamwise profile come with mean_fields (they cost a
  // few column scans); the rest is optional. The defaults are the paper's, for R = 0.07 m;
  // spec_validation scales them with R.
  bool trajectories = true;  // needs mean_fields
  std::vector<double> trajectory_seeds_x = {-0.05, -0.04, -0.03, -0.02, -0.01, 0.0};  // m
  double trajectory_height = 0.002;  // m above the wall, along the wall normal
  bool topography = true;            // needs mean_fields
  std::vector<double> topography_planes_y = {0.035, 0.0, -0.035};  // m
  bool wall_profiles = true;  // lines a, b, c and both slip estimates; needs mean_fields
  bool recirculation = true;  // per-particle flowing-layer entries (core/analysis/recirculation.h)
  // Band deformation (core/analysis/band_tracker.h): particles tagged in band_x_min <= x <=
  // band_x_max at the start of sampling, shown after band_circulations recirculation times; needs
  // recirculation (its measured time is the circulation time). Not derived from the mean fields,
  // only on their grid.
  bool band = true;
  double band_x_min = -0.04, band_x_max = -0.03;  // m
  int band_circulations = 2;
  double band_slab_half_width = 0.0;  // m, the cut |y| <= this; 0 = 1.5 d
};

struct SimConfig {
  // Scene
  double tumbler_radius = 0.07;  // R, m
  double fill = 0.3;             // settled bed volume / tumbler volume
  double roughness = 0.0;        // wall-particle diameter d_w, m; 0 = smooth wall
  double rpm = 15.0;
  double d = 0.004;              // nominal particle diameter, m
  double polydispersity = 0.05;  // diameters uniform in [(1-p) d, (1+p) d]
  double packing = 0.6;          // bulk packing used to turn fill into a count
  // Material (SPEC: cellulose acetate)
  double density = 1308.0;  // kg/m^3
  double restitution = 0.87;
  double friction = 0.7;       // particle-particle
  double wall_friction = 0.7;  // particle-wall
  // Numerics
  double collision_time = 1e-4;  // tc, s
  double dt_fraction = 50.0;     // tc / dt
  // Fewest steps per contact the engine accepts (StabilityGuard::CheckResolution). Only the
  // stability sweep (demd run --unchecked-fidelity) lowers it, to find where runs break down.
  double min_steps_per_contact = 10.0;
  // Protocol
  double settle_time = 1.0;  // longest settling, s
  double warmup_revolutions = 1.0;
  double sample_revolutions = 1.0;
  uint64_t seed = 1;
  int threads = 0;  // 0 = all hardware threads
  OutputConfig outputs;

  double dt() const { return collision_time / dt_fraction; }
  double omega() const;  // rad/s
};

constexpr double kGravity = 9.81;  // m/s^2, along -z
constexpr double kPi = 3.14159265358979323846;

inline double SimConfig::omega() const { return rpm * 2.0 * kPi / 60.0; }

// N = round(f (4/3) pi R^3 phi / <v_p>) with <v_p> the mean volume of the size distribution
// (SPEC "Geometry and frame").
int64_t BedParticleCount(const SimConfig& config);

// Upper bound of the rough wall generator's particle count for this scene (0 when smooth): the
// hexagonal count, which the generated layer reaches to 93-96%; sizes jobs before they run.
int64_t EstimatedWallParticleCount(const SimConfig& config);

}  // namespace dem
