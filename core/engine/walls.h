// Walls: bodies of infinite mass that reuse the particle contact kernel (core/engine/contact_law.h)
// with m_eff = m_i. Each wall type only supplies the contact geometry (normal, overlap, velocity of
// the wall at the contact point); ApplyWallContact does the rest (the smooth sphere calls the same
// kernel on SIMD packs of contacts), so every wall obeys exactly the same law.
//
//  - SmoothSphereWall: the inside of a sphere of radius R centred at the origin, rotating rigidly
//  with
//    angular velocity Omega (the tumbler). One possible contact per particle, history per particle.
//    Only particles near the surface (|x| > R - r - skin at the last list build) are tested.
//  - PlaneWall: a fixed half-space boundary (tests: inclines, flat impacts). Every particle is
//    tested; history per particle.
//  - The rough wall (fixed spheres rotating with the tumbler) is in
//  core/engine/rough_wall_contacts.h.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/engine/archive.h"
#include "core/engine/contact_law.h"
#include "core/engine/particles.h"
#include "core/engine/simd.h"

namespace dem {

// Applies one wall contact to particle i: n points from the wall into the particle, delta > 0,
// wall_velocity is the wall's velocity at the contact point, `reach` the pair size used for the
// overlap ratio (the particle diameter for a flat wall, r_i + r_w for a wall sphere). In
// components, like the pair loop: the rough wall calls it for every touching wall sphere.
template <bool kFriction>
inline void ApplyWallContact(const ContactParams& params, double dt, const double n[3],
                             double delta, const double wall_velocity[3], double reach, size_t i,
                             Particles& p, Vec3* zeta, double* max_overlap_ratio) {
  const double ri = p.radius[i];
  const double* vi = p.v[i].data();
  double v[3] = {vi[0] - wall_velocity[0], vi[1] - wall_velocity[1], vi[2] - wall_velocity[2]};
  if constexpr (kFriction) {  // v -= r_i (w_i x n)
    const double* wi = p.w[i].data();
    v[0] -= ri * (wi[1] * n[2] - wi[2] * n[1]);
    v[1] -= ri * (wi[2] * n[0] - wi[0] * n[2]);
    v[2] -= ri * (wi[0] * n[1] - wi[1] * n[0]);
  }
  double f[3], ft[3];
  ContactKernel<kFriction>(params, n, delta, p.mass[i], v, dt, kFriction ? zeta->data() : nullptr,
                           f, ft);
  double* fi = p.f[i].data();
  fi[0] += f[0];
  fi[1] += f[1];
  fi[2] += f[2];
  if constexpr (kFriction) {  // torque -r_i n x ft
    double* ti = p.torque[i].data();
    ti[0] -= ri * (n[1] * ft[2] - n[2] * ft[1]);
    ti[1] -= ri * (n[2] * ft[0] - n[0] * ft[2]);
    ti[2] -= ri * (n[0] * ft[1] - n[1] * ft[0]);
  }
  if (delta > *max_overlap_ratio * reach) *max_overlap_ratio = delta / reach;
}

struct SmoothSphereWall {
  double radius = 0.0;
  // Particles with |x| > R - r - skin at the last build; only these are tested.
  std::vector<uint32_t> candidates;
  std::vector<Vec3> zeta;  // per particle (index = particle index), tangential history

  // The radius comes from the scene; the candidates and springs are the state. `n`: the particle
  // count; restored candidates must be ascending particle indices (the force loop indexes by them
  // and finds each thread's by binary search).
  void Visit(Archive& ar, size_t n) {
    ar.Field("candidates", candidates);
    ar.Field("zeta", zeta);
    if (!ar.loading()) return;
    if (zeta.size() != n) ar.Fail("smooth_wall: zeta size");
    for (size_t c = 0; c < candidates.size(); ++c) {
      if (candidates[c] >= n || (c > 0 && candidates[c] <= candidates[c - 1])) {
        ar.Fail("smooth_wall: candidates are not ascending particle indices");
        return;
      }
    }
  }

  void SelectCandidates(const Particles& p, double skin) {
    candidates.clear();
    for (size_t i = 0; i < p.size(); ++i) {
      const double inner = radius - p.radius[i] - skin;
      if (inner <= 0.0 || p.x[i].squaredNorm() > inner * inner)
        candidates.push_back(static_cast<uint32_t>(i));
    }
  }

  // Adds wall forces to candidates [begin, end) of the list; omega is the tumbler's angular
  // velocity. In chunks: which candidates touch (a spring cleared where one does not), then the
  // law on the touching ones in SIMD lanes, as the pair loop's pass 2 (a bed touches the wall over
  // a fifth of the sphere, so a scalar law there was 7% of a step). Out of line, as each wall's:
  // one call per thread and step, and a profile tells the walls from the pair loop
  // (bench/time_split.sh).
  template <bool kFriction>
  [[gnu::noinline]] void AddForces(const ContactParams& params, double dt, const Vec3& omega,
                                   size_t begin, size_t end, Particles& p,
                                   double* max_overlap_ratio) {
    Touching t;
    for (size_t c = begin; c < end;) {
      t.count = 0;
      for (; c < end && t.count < Touching::kChunk; ++c) {
        const uint32_t i = candidates[c];
        const double dist = p.x[i].norm();
        const double delta = dist + p.radius[i] - radius;
        if (delta <= 0.0 || dist == 0.0) {
          if constexpr (kFriction) zeta[i].setZero();
          continue;
        }
        t.index[t.count] = i;
        t.dist[t.count] = dist;
        t.delta[t.count] = delta;
        ++t.count;
      }
      if (t.count > 0) LawOnTouching<kFriction>(params, dt, omega, t, p, max_overlap_ratio);
    }
  }

 private:
  // Touching candidates of one chunk, padded to whole packs by repeating the last.
  struct Touching {
    static constexpr uint32_t kChunk = 64;
    uint32_t count = 0;
    alignas(64) uint32_t index[kChunk + simd::kLanes];
    alignas(64) double dist[kChunk + simd::kLanes];
    alignas(64) double delta[kChunk + simd::kLanes];
  };

  template <bool kFriction>
  void LawOnTouching(const ContactParams& params, double dt, const Vec3& omega, Touching& t,
                     Particles& p, double* max_overlap_ratio) {
    using P = simd::Pack;
    constexpr uint32_t L = simd::kLanes;
    for (uint32_t l = t.count; l % L != 0; ++l) {
      t.index[l] = t.index[t.count - 1];
      t.dist[l] = t.dist[t.count - 1];
      t.delta[l] = t.delta[t.count - 1];
    }
    for (uint32_t k0 = 0; k0 < t.count; k0 += L) {
      const uint32_t* ii = t.index + k0;
      alignas(64) uint32_t i3[L];
      for (uint32_t l = 0; l < L; ++l) i3[l] = 3 * ii[l];
      P x[3], v[3], n[3], z[3], f[3], ft[3];
      simd::GatherVec3(Flat(p.x), i3, x);
      simd::GatherVec3(Flat(p.v), i3, v);
      const P inv_dist = 1.0 / simd::Load(t.dist + k0);
      for (int e = 0; e < 3; ++e) n[e] = -x[e] * inv_dist;  // inward: the wall pushes along n
      // The wall's velocity at the contact, omega x (R out) with out = -n.
      const P u[3] = {-radius * n[0], -radius * n[1], -radius * n[2]};
      v[0] -= omega[1] * u[2] - omega[2] * u[1];
      v[1] -= omega[2] * u[0] - omega[0] * u[2];
      v[2] -= omega[0] * u[1] - omega[1] * u[0];
      const P r = simd::GatherLanes<P>(p.radius.data(), ii);
      if constexpr (kFriction) {  // v -= r_i (w_i x n)
        P w[3];
        simd::GatherVec3(Flat(p.w), i3, w);
        simd::GatherVec3(Flat(zeta), i3, z);
        v[0] -= r * (w[1] * n[2] - w[2] * n[1]);
        v[1] -= r * (w[2] * n[0] - w[0] * n[2]);
        v[2] -= r * (w[0] * n[1] - w[1] * n[0]);
      }
      const P delta = simd::Load(t.delta + k0);
      ContactKernel<kFriction>(params, n, delta, simd::GatherLanes<P>(p.mass.data(), ii), v, dt, z,
                               f, ft);
      // -r_i n x ft, the torque, without r_i (applied per lane below).
      const P q[3] = {n[1] * ft[2] - n[2] * ft[1], n[2] * ft[0] - n[0] * ft[2],
                      n[0] * ft[1] - n[1] * ft[0]};
      for (uint32_t l = 0; l < L && k0 + l < t.count; ++l) {
        const uint32_t i = ii[l];
        for (int e = 0; e < 3; ++e) p.f[i][e] += f[e][l];
        if constexpr (kFriction) {
          for (int e = 0; e < 3; ++e) {
            p.torque[i][e] -= p.radius[i] * q[e][l];
            zeta[i][e] = z[e][l];
          }
        }
        const double reach = 2.0 * p.radius[i];
        if (delta[l] > *max_overlap_ratio * reach) *max_overlap_ratio = delta[l] / reach;
      }
    }
  }
};

struct PlaneWall {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  // unit, pointing into the region where particles live
  std::vector<Vec3> zeta;       // per particle

  void Visit(Archive& ar) { ar.Field("zeta", zeta); }

  template <bool kFriction>
  [[gnu::noinline]] void AddForces(const ContactParams& params, double dt, size_t begin, size_t end,
                                   Particles& p, double* max_overlap_ratio) {
    for (size_t i = begin; i < end; ++i) {
      const double delta = p.radius[i] - (p.x[i] - point).dot(normal);
      if (delta <= 0.0) {
        if constexpr (kFriction) zeta[i].setZero();
        continue;
      }
      constexpr double kFixed[3] = {0.0, 0.0, 0.0};
      ApplyWallContact<kFriction>(params, dt, normal.data(), delta, kFixed, 2.0 * p.radius[i], i, p,
                                  &zeta[i], max_overlap_ratio);
    }
  }
};

}  // namespace dem
