// Velocity Verlet for positions, velocities and angular velocities (spheres need no orientation),
// in the kick-drift-kick form of LAMMPS fix nve/sphere:
//   v(t + dt/2) = v(t) + dt/2 a(t);   x(t + dt) = x(t) + dt v(t + dt/2);   forces at x(t + dt);
//   v(t + dt)   = v(t + dt/2) + dt/2 a(t + dt),
// and the same for omega with torque / I. Velocity-dependent forces (damping, tangential spring)
// see the half-step velocities, as in LAMMPS. The drift also returns the largest squared
// displacement since the neighbour list was built, so the rebuild test costs no extra pass over the
// particles. Every multiply-add is an explicit std::fma: with -ffp-contract=fast the compiler would
// choose which ones to fuse per loop, and the two kicks in one loop of World::Run
// (KickDriftRange<., 2>) must give the bits of the separate passes they replace.
#pragma once

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/engine/force_compute.h"
#include "core/engine/particles.h"
#include "core/engine/thread_team.h"

namespace dem {

class VelocityVerlet {
 public:
  // One half kick of one velocity component, v + (dt/2) (f / m + g), and of one spin component,
  // w + (dt/2) torque / I: every kick of every pass is these, so that KickRange followed by
  // KickDriftRange and the two kicks of KickDriftRange<., 2> round alike.
  static double HalfKick(double v, double hm, double f, double h, double g) {
    return std::fma(h, g, std::fma(hm, f, v));
  }
  static double HalfSpin(double w, double hi, double t) { return std::fma(hi, t, w); }

  VelocityVerlet(double dt, const Vec3& gravity) : dt_(dt), gravity_(gravity) {}
  double dt() const { return dt_; }
  const Vec3& gravity() const { return gravity_; }

  // First half kick and drift of all particles on the threads of `team`; returns max |x - x_ref|^2.
  // `work` (NeighborList::work_) splits the particles between threads as the force loop splits its
  // rows, so that each thread drifts the particles whose forces it computes and kicks next: their
  // cache lines stay in its core.
  template <bool kRotation>
  double KickDrift(Particles& p, const std::vector<Vec3>& x_ref, const std::vector<uint64_t>& work,
                   ThreadTeam& team) const {
    const size_t n = p.size();
    assert(work.size() == n + 1);                   // World builds the list before the first step
    std::vector<double> partial(team.size(), 0.0);  // each share's largest displacement
    team.Run([&](int share, int shares) {
      size_t b, e;
      BalancedShare(work, n, share, shares, &b, &e);
      partial[share] = KickDriftRange<kRotation>(p, x_ref, b, e);
    });
    return *std::max_element(partial.begin(), partial.end());
  }

  // The first half kick and drift of particles [begin, end); returns their max |x - x_ref|^2.
  // kKicks = 2: the closing kick of the step before first, in the same loop (World::Run, inside
  // that step's force loop), so that v and w are loaded and stored once; each kick the same fused
  // HalfKick and HalfSpin as KickRange, so the bits are those of the separate passes
  // (DeterminismTest.RunGivesTheBitsOfSingleSteps). Plain restrict-qualified loops over the
  // doubles of the Vec3 arrays (3 contiguous doubles each) so that the compiler vectorises them.
  template <bool kRotation, int kKicks = 1>
  [[gnu::noinline]] double KickDriftRange(Particles& p, const std::vector<Vec3>& x_ref,
                                          size_t begin, size_t end) const {
    static_assert(kKicks == 1 || kKicks == 2);
    const double h = 0.5 * dt_, dt = dt_;
    const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
    double* __restrict x = Flat(p.x);
    double* __restrict v = Flat(p.v);
    double* __restrict w = Flat(p.w);
    const double* __restrict f = Flat(p.f);
    const double* __restrict t = Flat(p.torque);
    const double* __restrict xr = Flat(x_ref);
    const double* __restrict im = p.inv_mass.data();
    const double* __restrict ii = p.inv_inertia.data();
    const int64_t b = static_cast<int64_t>(begin), e = static_cast<int64_t>(end);
    double max_d2 = 0.0;
#pragma omp simd reduction(max : max_d2)
    for (int64_t i = b; i < e; ++i) {
      const double hm = h * im[i];
      double v0 = v[3 * i], v1 = v[3 * i + 1], v2 = v[3 * i + 2];
      for (int k = 0; k < kKicks; ++k) {
        v0 = HalfKick(v0, hm, f[3 * i], h, g0);
        v1 = HalfKick(v1, hm, f[3 * i + 1], h, g1);
        v2 = HalfKick(v2, hm, f[3 * i + 2], h, g2);
      }
      v[3 * i] = v0;
      v[3 * i + 1] = v1;
      v[3 * i + 2] = v2;
      x[3 * i] = std::fma(dt, v0, x[3 * i]);
      x[3 * i + 1] = std::fma(dt, v1, x[3 * i + 1]);
      x[3 * i + 2] = std::fma(dt, v2, x[3 * i + 2]);
      if (kRotation) {
        const double hi = h * ii[i];
        double w0 = w[3 * i], w1 = w[3 * i + 1], w2 = w[3 * i + 2];
        for (int k = 0; k < kKicks; ++k) {
          w0 = HalfSpin(w0, hi, t[3 * i]);
          w1 = HalfSpin(w1, hi, t[3 * i + 1]);
          w2 = HalfSpin(w2, hi, t[3 * i + 2]);
        }
        w[3 * i] = w0;
        w[3 * i + 1] = w1;
        w[3 * i + 2] = w2;
      }
      const double d0 = x[3 * i] - xr[3 * i], d1 = x[3 * i + 1] - xr[3 * i + 1],
                   d2 = x[3 * i + 2] - xr[3 * i + 2];
      max_d2 = std::max(max_d2, std::fma(d2, d2, std::fma(d1, d1, d0 * d0)));
    }
    return max_d2;
  }

  // Second half kick with the forces at the new positions, on particles [begin, end): World runs
  // it inside the force loop's parallel region, each thread on its own rows.
  // Out of line (one call per thread and step), so that a profile tells it from the pair loop
  // around it (bench/time_split.sh).
  template <bool kRotation>
  [[gnu::noinline]] void KickRange(Particles& p, size_t begin, size_t end) const {
    const double h = 0.5 * dt_;
    const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
    const int64_t b = static_cast<int64_t>(begin), n = static_cast<int64_t>(end);
    double* __restrict v = Flat(p.v);
    double* __restrict w = Flat(p.w);
    const double* __restrict f = Flat(p.f);
    const double* __restrict t = Flat(p.torque);
    const double* __restrict im = p.inv_mass.data();
    const double* __restrict ii = p.inv_inertia.data();
#pragma omp simd
    for (int64_t i = b; i < n; ++i) {
      const double hm = h * im[i];
      v[3 * i] = HalfKick(v[3 * i], hm, f[3 * i], h, g0);
      v[3 * i + 1] = HalfKick(v[3 * i + 1], hm, f[3 * i + 1], h, g1);
      v[3 * i + 2] = HalfKick(v[3 * i + 2], hm, f[3 * i + 2], h, g2);
      if (kRotation) {
        const double hi = h * ii[i];
        w[3 * i] = HalfSpin(w[3 * i], hi, t[3 * i]);
        w[3 * i + 1] = HalfSpin(w[3 * i + 1], hi, t[3 * i + 1]);
        w[3 * i + 2] = HalfSpin(w[3 * i + 2], hi, t[3 * i + 2]);
      }
    }
  }

 private:
  double dt_;
  Vec3 gravity_;
};

}  // namespace dem
