#include "core/analysis/observables.h"

#include <cmath>

namespace dem {

BulkObservables ComputeBulkObservables(const MeanFields& fields, double tumbler_radius,
                                       const std::vector<double>& planes_y_m) {
  BulkObservables b;
  b.angle = ComputeAngleOfRepose(fields, tumbler_radius);
  FlowingLayerOptions layer;
  layer.planes_y_m = planes_y_m;
  b.flowing_layer = ComputeFlowingLayer(fields, layer);
  b.surface_speed = ComputeSurfaceSpeed(fields, b.angle.angle_deg);
  return b;
}

NearWallSnapshots::NearWallSnapshots(double wall_radius, double wall_distance_radii)
    : wall_radius_(wall_radius), radii_(wall_distance_radii) {}

void NearWallSnapshots::Capture(const Particles& p) {
  for (size_t k = 0; k < p.size(); ++k) {
    const double inner = wall_radius_ - radii_ * p.radius[k];
    if (p.x[k].squaredNorm() < inner * inner) continue;
    for (int a = 0; a < 3; ++a) {
      position_.push_back(p.x[k][a]);
      velocity_.push_back(p.v[k][a]);
    }
    radius_.push_back(p.radius[k]);
  }
  ++snapshots_;
}

Observables ComputeObservables(const MeanFields& fields, const SimConfig& config,
                               const NearWallSnapshots* near_wall) {
  Observables o;
  const OutputConfig& out = config.outputs;
  if (!out.mean_fields || fields.nx == 0) return o;
  o.computed = true;
  const double r = config.tumbler_radius;
  o.bulk = ComputeBulkObservables(fields, r,
                                  out.topography ? out.topography_planes_y : std::vector<double>{});
  o.streamwise = ComputeStreamwiseProfile(fields, o.bulk.angle.angle_deg);
  if (out.trajectories) {
    o.trajectory_height_m = out.trajectory_height;
    for (const Eigen::Vector3d& seed :
         TrajectorySeeds(out.trajectory_seeds_x, r, out.trajectory_height))
      o.trajectories.push_back(IntegrateTrajectory(fields, seed));
  }
  if (out.wall_profiles) {
    o.wall_profiles_computed = true;
    const SurfacePlane plane = PlaneOf(o.bulk.angle);
    const WallLineAngles angles;
    const WallProfiles w = ComputeWallProfiles(fields, r, plane, angles);
    o.wall_a.profile = w.a;
    o.wall_b.profile = w.b;
    o.wall_c.profile = w.c;
    if (near_wall != nullptr && near_wall->snapshots() > 0) {
      o.near_wall_snapshots = near_wall->snapshots();
      auto slip = [&](double angle_deg) {
        return SlipFromParticles(near_wall->position(), near_wall->velocity(), near_wall->radius(),
                                 r, plane, angle_deg);
      };
      o.wall_a.particle_slip = slip(angles.a_deg);
      o.wall_b.particle_slip = slip(angles.b_deg);
      o.wall_c.particle_slip = slip(angles.c_deg);
    }
  }
  return o;
}

}  // namespace dem
