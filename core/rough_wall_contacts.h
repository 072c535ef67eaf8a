// Contacts between bed particles and the rough wall (core/rough_wall.h). The wall particles are fixed
// in the tumbler frame, which is turned by an angle theta about the x axis relative to the lab frame:
// they are never integrated nor re-binned. At each list build every bed particle near the wall is
// turned into the tumbler frame (rotation by -theta) and the wall grid gives its candidate wall
// particles; between builds a wall centre is turned into the lab frame (rotation by theta) to evaluate
// the contact with the same kernel as everywhere (infinite mass, wall velocity Omega x r_w).
//
// The list stays valid while no candidate has moved more than skin/2 in the tumbler frame (the wall
// turning under a resting particle counts), in addition to the lab-frame test of the pair list.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include "core/particles.h"
#include "core/rough_wall.h"
#include "core/walls.h"

namespace dem {

// Lab <- tumbler: rotation by theta about x.
inline Vec3 RotateX(const Vec3& a, double c, double s) {
  return Vec3(a[0], c * a[1] - s * a[2], s * a[1] + c * a[2]);
}

class RoughWallContacts {
 public:
  RoughWallContacts(std::shared_ptr<const RoughWall> wall, double tumbler_radius, double skin,
                    bool keep_history)
      : wall_(std::move(wall)), tumbler_radius_(tumbler_radius), skin_(skin),
        keep_history_(keep_history) {}

  const RoughWall& wall() const { return *wall_; }
  std::shared_ptr<const RoughWall> shared_wall() const { return wall_; }
  double tumbler_radius() const { return tumbler_radius_; }
  void set_skin(double skin) { skin_ = skin; }
  size_t pair_count() const { return k_.size(); }

  // Rebuilds the candidate pairs at tumbler angle theta. `previous_index` as in NeighborList::Build.
  void Build(const Particles& p, double theta, const std::vector<uint32_t>& previous_index,
             int threads);
  // True when a candidate moved more than skin/2 in the tumbler frame since the build.
  bool NeedsRebuild(const Particles& p, double theta) const;

  // Adds the forces of candidate particles [begin, end) of `particles()`; omega about x.
  template <bool kFriction>
  void AddForces(const ContactParams& params, double dt, double omega, double theta, size_t begin,
                 size_t end, Particles& p, double* max_overlap_ratio);

  // Particles with at least one candidate wall particle.
  const std::vector<uint32_t>& particles() const { return particles_; }

 private:
  std::shared_ptr<const RoughWall> wall_;
  double tumbler_radius_;
  double skin_;
  bool keep_history_;
  std::vector<uint32_t> particles_;
  std::vector<Vec3> x_ref_tumbler_;  // per entry of particles_
  std::vector<uint32_t> start_;      // CSR over all bed particles (N + 1)
  std::vector<uint32_t> k_;          // wall-particle indices, increasing within a row
  std::vector<Vec3> zeta_;
};

template <bool kFriction>
void RoughWallContacts::AddForces(const ContactParams& params, double dt, double omega,
                                  double theta, size_t begin, size_t end, Particles& p,
                                  double* max_overlap_ratio) {
  const double c = std::cos(theta), s = std::sin(theta);
  const double rw = 0.5 * wall_->diameter();
  const Vec3 omega_vec(omega, 0.0, 0.0);
  for (size_t q = begin; q < end; ++q) {
    const uint32_t i = particles_[q];
    const double ri = p.radius[i];
    for (uint32_t e = start_[i]; e < start_[i + 1]; ++e) {
      const Vec3 cw = RotateX(wall_->centre(k_[e]), c, s);
      const Vec3 d = p.x[i] - cw;
      const double touch = ri + rw;
      const double d2 = d.squaredNorm();
      if (d2 >= touch * touch) {
        if constexpr (kFriction) zeta_[e].setZero();
        continue;
      }
      const double dist = std::sqrt(d2);
      const Vec3 n = d / dist;
      const Vec3 wall_velocity = omega_vec.cross(cw + rw * n);
      ApplyWallContact<kFriction>(params, dt, n, touch - dist, wall_velocity, touch, i, p,
                                  kFriction ? &zeta_[e] : nullptr, max_overlap_ratio);
    }
  }
}

}  // namespace dem
