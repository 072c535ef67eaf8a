// Velocity Verlet for positions, velocities and angular velocities (spheres need no orientation), in
// the kick-drift-kick form of LAMMPS fix nve/sphere:
//   v(t + dt/2) = v(t) + dt/2 a(t);   x(t + dt) = x(t) + dt v(t + dt/2);   forces at x(t + dt);
//   v(t + dt)   = v(t + dt/2) + dt/2 a(t + dt),
// and the same for omega with torque / I. Velocity-dependent forces (damping, tangential spring) see
// the half-step velocities, as in LAMMPS. The drift also returns the largest squared displacement since
// the neighbour list was built, so the rebuild test costs no extra pass over the particles.
#pragma once

#include <algorithm>

#include "core/force_compute.h"
#include "core/particles.h"

namespace dem {

class VelocityVerlet {
 public:
  VelocityVerlet(double dt, const Vec3& gravity) : dt_(dt), gravity_(gravity) {}
  double dt() const { return dt_; }
  const Vec3& gravity() const { return gravity_; }

  // First half kick and drift; returns max |x - x_ref|^2.
  template <bool kRotation>
  double KickDrift(Particles& p, const std::vector<Vec3>& x_ref, int threads) const {
    const double h = 0.5 * dt_;
    const int64_t n = static_cast<int64_t>(p.size());
    double max_d2 = 0.0;
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1) \
    reduction(max : max_d2)
    for (int64_t i = 0; i < n; ++i) {
      p.v[i] += h * (p.f[i] * p.inv_mass[i] + gravity_);
      p.x[i] += dt_ * p.v[i];
      if (kRotation) p.w[i] += (h * p.inv_inertia[i]) * p.torque[i];
      max_d2 = std::max(max_d2, (p.x[i] - x_ref[i]).squaredNorm());
    }
    return max_d2;
  }

  // Second half kick with the forces at the new positions.
  template <bool kRotation>
  void Kick(Particles& p, int threads) const {
    const double h = 0.5 * dt_;
    const int64_t n = static_cast<int64_t>(p.size());
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
    for (int64_t i = 0; i < n; ++i) {
      p.v[i] += h * (p.f[i] * p.inv_mass[i] + gravity_);
      if (kRotation) p.w[i] += (h * p.inv_inertia[i]) * p.torque[i];
    }
  }

 private:
  double dt_;
  Vec3 gravity_;
};

}  // namespace dem
