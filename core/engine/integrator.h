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
#include "core/engine/simd.h"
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
  // (DeterminismTest.RunGivesTheBitsOfSingleSteps). Four particles at a time on the Vec3 arrays as
  // they lie in memory (KickDriftFours), the rest one by one with the same roundings.
  template <bool kRotation, int kKicks = 1>
  [[gnu::noinline]] double KickDriftRange(Particles& p, const std::vector<Vec3>& x_ref,
                                          size_t begin, size_t end) const {
    static_assert(kKicks == 1 || kKicks == 2);
    const Arrays a = ArraysOf(p, &x_ref);
    size_t i = begin;
    double max_d2 = 0.0;
#if defined(DEM_HAVE_VEC3X4)
    max_d2 = KickDriftFours<kRotation, kKicks, true>(a, &i, end);
#endif
#pragma omp simd reduction(max : max_d2)
    for (size_t k = i; k < end; ++k)
      max_d2 = std::max(max_d2, KickDriftOne<kRotation, kKicks, true>(a, k));
    return max_d2;
  }

  // Second half kick with the forces at the new positions, on particles [begin, end): World runs
  // it inside the force loop's parallel region, each thread on its own rows.
  // Out of line (one call per thread and step), so that a profile tells it from the pair loop
  // around it (bench/time_split.sh).
  template <bool kRotation>
  [[gnu::noinline]] void KickRange(Particles& p, size_t begin, size_t end) const {
    const Arrays a = ArraysOf(p, nullptr);
    size_t i = begin;
#if defined(DEM_HAVE_VEC3X4)
    KickDriftFours<kRotation, 1, false>(a, &i, end);
#endif
    for (; i < end; ++i) KickDriftOne<kRotation, 1, false>(a, i);
  }

 private:
  // The flat arrays of the kicks and the drift (x and xr unused without the drift).
  struct Arrays {
    double* __restrict x;
    double* __restrict v;
    double* __restrict w;
    const double* __restrict f;
    const double* __restrict t;
    const double* __restrict xr;
    const double* __restrict im;
    const double* __restrict ii;
  };
  static Arrays ArraysOf(Particles& p, const std::vector<Vec3>* x_ref) {
    return {Flat(p.x),         Flat(p.v),           Flat(p.w),
            Flat(p.f),         Flat(p.torque),      x_ref ? Flat(*x_ref) : nullptr,
            p.inv_mass.data(), p.inv_inertia.data()};
  }

  // kKicks half kicks of particle i, then (kDrift) its drift; returns its |x - x_ref|^2 (0
  // without the drift).
  template <bool kRotation, int kKicks, bool kDrift>
  [[gnu::always_inline]] double KickDriftOne(const Arrays& a, size_t i) const {
    const double h = 0.5 * dt_;
    const double hm = h * a.im[i];
    double* v = a.v + 3 * i;
    for (int c = 0; c < 3; ++c) {
      double vc = v[c];
      for (int k = 0; k < kKicks; ++k) vc = HalfKick(vc, hm, a.f[3 * i + c], h, gravity_[c]);
      v[c] = vc;
    }
    if (kRotation) {
      const double hi = h * a.ii[i];
      for (int c = 0; c < 3; ++c) {
        double wc = a.w[3 * i + c];
        for (int k = 0; k < kKicks; ++k) wc = HalfSpin(wc, hi, a.t[3 * i + c]);
        a.w[3 * i + c] = wc;
      }
    }
    if (!kDrift) return 0.0;
    double d[3];
    for (int c = 0; c < 3; ++c) {
      a.x[3 * i + c] = std::fma(dt_, v[c], a.x[3 * i + c]);
      d[c] = a.x[3 * i + c] - a.xr[3 * i + c];
    }
    return std::fma(d[2], d[2], std::fma(d[1], d[1], d[0] * d[0]));
  }

#if defined(DEM_HAVE_VEC3X4)
  // KickDriftOne on particles *i, *i + 1, ... four at a time while four are left (advancing *i
  // past them), on the three packs that four Vec3s fill (simd::SpreadOverVec3x4): the same fused
  // multiply-adds in the same order per component, so the same bits. GCC vectorised the one-kick
  // loop only by shuffling each array into axes and back, and left the two-kick loop scalar.
  // Returns the largest |x - x_ref|^2 among them (0 without the drift or if none).
  template <bool kRotation, int kKicks, bool kDrift>
  [[gnu::always_inline]] double KickDriftFours(const Arrays& a, size_t* i, size_t end) const {
    using simd::Load;
    using simd::Pack;
    using simd::Store;
    const Pack h = simd::Splat<Pack>(0.5 * dt_), dt = simd::Splat<Pack>(dt_);
    const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
    const Pack g[3] = {Pack{g0, g1, g2, g0}, Pack{g1, g2, g0, g1}, Pack{g2, g0, g1, g2}};
    Pack max_d2 = simd::Splat<Pack>(0.0);
    for (; *i + 4 <= end; *i += 4) {
      const size_t q = 3 * *i;  // the first of the 12 doubles
      Pack hm[3], x[3];
      simd::SpreadOverVec3x4(h * Load(a.im + *i), hm);
      for (int c = 0; c < 3; ++c) {
        Pack v = Load(a.v + q + 4 * c);
        const Pack f = Load(a.f + q + 4 * c);
        for (int k = 0; k < kKicks; ++k)
          v = _mm256_fmadd_pd(h, g[c], _mm256_fmadd_pd(hm[c], f, v));  // HalfKick
        Store(a.v + q + 4 * c, v);
        if (kDrift) {
          x[c] = _mm256_fmadd_pd(dt, v, Load(a.x + q + 4 * c));
          Store(a.x + q + 4 * c, x[c]);
        }
      }
      if (kRotation) {
        Pack hi[3];
        simd::SpreadOverVec3x4(h * Load(a.ii + *i), hi);
        for (int c = 0; c < 3; ++c) {
          Pack w = Load(a.w + q + 4 * c);
          const Pack t = Load(a.t + q + 4 * c);
          for (int k = 0; k < kKicks; ++k) w = _mm256_fmadd_pd(hi[c], t, w);  // HalfSpin
          Store(a.w + q + 4 * c, w);
        }
      }
      if (kDrift) {
        Pack d[3];
        simd::AxesOfVec3x4(x[0] - Load(a.xr + q), x[1] - Load(a.xr + q + 4),
                           x[2] - Load(a.xr + q + 8), d);
        max_d2 = simd::MaxOrKeep(
            max_d2, _mm256_fmadd_pd(d[2], d[2], _mm256_fmadd_pd(d[1], d[1], d[0] * d[0])));
      }
    }
    return simd::MaxLane(max_d2);
  }
#endif

  double dt_;
  Vec3 gravity_;
};

}  // namespace dem
