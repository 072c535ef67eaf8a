// The paper's observables (SPEC "Observables"), derived once from the accumulated mean fields at
// the end of the sampling window, and the running subset streamed in WatchJob frames. Both go
// through ComputeBulkObservables, so a frame taken at the end of the window shows the final values.
// Pure analysis (core/analysis/field_analysis.h) over MeanFields, plus near-wall particle snapshots
// for the second slip estimate and the recirculation tracker (core/analysis/recirculation.h).
#pragma once

#include <cstdint>
#include <vector>

#include "core/analysis/field_analysis.h"
#include "core/analysis/mean_fields.h"
#include "core/analysis/recirculation.h"
#include "core/engine/archive.h"
#include "core/engine/particles.h"
#include "core/scene/sim_config.h"

namespace dem {

// The angle of repose at the equator (with its free-surface profile), the flowing layer (the centre
// column, and topographies at planes_y_m) and the mean surface speed around the centre, 2 mm below
// the surface. `planes_y_m` empty: the centre column only, a handful of column scans.
struct BulkObservables {
  AngleOfRepose angle;
  FlowingLayer flowing_layer;
  SurfaceSpeed surface_speed;
};
BulkObservables ComputeBulkObservables(const MeanFields& fields, double tumbler_radius,
                                       const std::vector<double>& planes_y_m = {});

// Bed particles within `wall_distance_radii` own radii of the wall (centre at |r| >= R - k r),
// captured a few dozen times over the window: the input of SlipFromParticles, which needs the free
// surface known only at the end. The shell holds a small fraction of the bed.
class NearWallSnapshots {
 public:
  NearWallSnapshots(double wall_radius, double wall_distance_radii = 1.5);
  void Capture(const Particles& p);
  int64_t snapshots() const { return snapshots_; }
  void Visit(Archive& ar) {
    ar.Field("snapshots", snapshots_);
    ar.Field("position", position_);
    ar.Field("velocity", velocity_);
    ar.Field("radius", radius_);
    if (ar.loading() &&
        (position_.size() != 3 * radius_.size() || velocity_.size() != position_.size()))
      ar.Fail("near_wall: arrays of different lengths");
  }
  const std::vector<double>& position() const { return position_; }  // flat M x 3, m
  const std::vector<double>& velocity() const { return velocity_; }  // flat M x 3, m/s
  const std::vector<double>& radius() const { return radius_; }      // M, m

 private:
  double wall_radius_, radii_;
  int64_t snapshots_ = 0;
  std::vector<double> position_, velocity_, radius_;
};

struct WallLineResult {
  WallProfile profile;         // v_f along the line, and slip by linear extrapolation
  ParticleSlip particle_slip;  // mean velocity of the particles at the wall near the surface
};

// The band deformation (SPEC "Observables"; computed by BandTracker, core/analysis/band_tracker.h):
// the compacity of the particles tagged in x_min <= x <= x_max at the start of sampling, counting
// only those in the slab |y| <= slab_half_width (the cut face at y = 0), on the (x, z) cells of the
// mean-field grid, averaged over intervals of interval_s. `initial` is the first interval; the
// final one is the interval nearest tag_time + circulations T (T the measured recirculation time).
struct BandDeformation {
  double x_min_m = 0.0 / 0.0, x_max_m = 0.0 / 0.0;
  double slab_half_width_m = 0.0 / 0.0;
  int64_t tagged_particles = 0;
  double tag_time_s = 0.0 / 0.0;  // simulated time of the tagging (first sample of the window)
  int nx = 0, nz = 0;
  double origin[2] = {0.0, 0.0};         // centre of cell (0, 0): x, z, m (the mean-field grid's)
  double spacing = 0.0;                  // m
  double interval_s = 0.0 / 0.0;         // averaging interval of one snapshot
  int64_t snapshots = 0;                 // snapshots kept (the last one may be a partial interval)
  double initial_time_s = 0.0 / 0.0;     // mean sample time of the first interval
  std::vector<float> initial_compacity;  // nz*nx, x fastest
  double time_s = 0.0 / 0.0;             // mean sample time of the chosen interval
  std::vector<float> compacity;          // nz*nx, x fastest
  int circulations_requested = 0;
  // The whole number of circulations shown (the requested one, or the largest that fits the
  // window), or, when not even one fits, the fraction (time_s - tag_time_s) / T; NaN when T is.
  double circulations = 0.0 / 0.0;
  double circulation_time_s = 0.0 / 0.0;  // T
};

struct Observables {
  bool computed = false;  // false without mean fields: everything below NaN or empty
  BulkObservables bulk;   // planes: config.outputs.topography_planes_y when topography is asked
  StreamwiseProfile streamwise;          // v_s versus x at y = 0, 2 mm below the surface
  std::vector<Trajectory> trajectories;  // one per seed, in the order of trajectory_seeds_x
  double trajectory_height_m = 0.0 / 0.0;
  bool wall_profiles_computed = false;
  WallLineResult wall_a, wall_b, wall_c;  // lines at -45, 0, +45 degrees (field_analysis.h)
  int64_t near_wall_snapshots = 0;
  bool recirculation_computed = false;
  Recirculation recirculation;
  bool band_computed = false;  // outputs.band with recirculation, and at least one sample
  BandDeformation band;

  double angle_of_repose_deg() const { return bulk.angle.angle_deg; }
  double surface_speed_m_s() const { return bulk.surface_speed.speed_m_s; }
  double flowing_layer_thickness_m() const { return bulk.flowing_layer.centre_thickness_m; }
  double recirculation_time_s() const { return recirculation.time_s; }
};

// Everything `outputs` asks for that the mean fields give (recirculation is the caller's: it comes
// from the particles during the run). `near_wall` may be null (particle slip then NaN).
Observables ComputeObservables(const MeanFields& fields, const SimConfig& config,
                               const NearWallSnapshots* near_wall);

}  // namespace dem
