// Walls: bodies of infinite mass that reuse the particle contact kernel (core/engine/contact_law.h)
// with m_eff = m_i. Each wall type only supplies the contact geometry (normal, overlap, velocity of
// the wall at the contact point); ApplyWallContact does the rest, so every wall obeys exactly the
// same law.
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
  // velocity. Out of line, as each wall's: one call per thread and step, and a profile tells the
  // walls from the pair loop (bench/time_split.sh).
  template <bool kFriction>
  [[gnu::noinline]] void AddForces(const ContactParams& params, double dt, const Vec3& omega,
                                   size_t begin, size_t end, Particles& p,
                                   double* max_overlap_ratio) {
    for (size_t c = begin; c < end; ++c) {
      const uint32_t i = candidates[c];
      const double dist = p.x[i].norm();
      const double delta = dist + p.radius[i] - radius;
      if (delta <= 0.0 || dist == 0.0) {
        if constexpr (kFriction) zeta[i].setZero();
        continue;
      }
      const Vec3 out = p.x[i] / dist;  // outward; the wall pushes along -out
      const Vec3 n = -out;
      const Vec3 wall_velocity = omega.cross(radius * out);
      ApplyWallContact<kFriction>(params, dt, n.data(), delta, wall_velocity.data(),
                                  2.0 * p.radius[i], i, p, &zeta[i], max_overlap_ratio);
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
