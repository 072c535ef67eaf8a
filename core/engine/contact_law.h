// The contact law of the paper (section "DEM Simulations") as a small stateless kernel, in the
// manner of LAMMPS GRANULAR: a parameter struct plus an inline function of the contact geometry and
// the contact's history. Particle-particle and particle-wall contacts (smooth sphere, plane,
// rough-wall particle) all call the same kernel; a wall is a body of infinite mass, so m_eff = m_i
// there.
//
// Normal force (linear spring-dashpot)
//   F_n = [k_n delta - 2 gamma_n m_eff (v_ij . n)] n,   n the unit vector from j to i,
//   v_ij the relative velocity of i with respect to j at the contact point, delta the overlap,
//   m_eff = m_i m_j / (m_i + m_j), gamma_n = -ln(e) / tc, k_n = m_eff [(pi / tc)^2 + gamma_n^2].
//
// Why e and tc come out exactly. With delta' = -(v_ij . n) the overlap of an isolated pair obeys
//   m_eff delta'' = -k_n delta - 2 gamma_n m_eff delta',  i.e.  delta'' + 2 gamma_n delta' + w0^2
//   delta = 0
// with w0^2 = k_n / m_eff = (pi / tc)^2 + gamma_n^2. This is an under-damped oscillator of
// frequency w = sqrt(w0^2 - gamma_n^2) = pi / tc, whatever the masses: starting at delta = 0 with
// approach speed v0,
//   delta(t) = (v0 / w) exp(-gamma_n t) sin(w t),
// which returns to zero at t = pi / w = tc (the contact duration), with separation speed
// v0 exp(-gamma_n tc) = v0 e (the restitution). Both hold only if the force follows the linear law
// until delta = 0, including the short attractive phase at the end of the contact where the dashpot
// outweighs the spring; clipping F_n at zero would end the contact early and raise e. So the kernel
// does not clip. Because k_n is per pair (through m_eff), every contact lasts tc, which is what
// makes dt = tc / 50 a uniform resolution; the paper's quoted k_n = 7.32e4 N/m is the nominal pair
// (see NominalStiffness).
//
// Tangential force (Cundall-Strack spring with a Coulomb limit, no tangential damping)
//   zeta = integral of the relative tangential velocity at the contact point since first contact,
//   kept in the current tangent plane (rotated with the contact, magnitude preserved),
//   F_t = -k_s zeta, truncated to |F_t| <= mu |F_n|; while sliding zeta = -F_t / k_s so that the
//   spring holds exactly the Coulomb force. This is the paper's F_t = -min(mu |F_n|, k_s |zeta|)
//   sgn(V_s). k_s is not given in the paper: k_s = (2/7) k_n. For solid spheres the tangential
//   motion of the contact point has effective mass (2/7) m_eff (translation plus rotation, I = m
//   d^2 / 10), so this choice gives the stick phase the same undamped frequency w0 as the normal
//   motion, and the same time step resolves both. It is also what the LAMMPS peer inputs use.
#pragma once

#include <cmath>

#include <Eigen/Core>

#include "core/engine/simd.h"

namespace dem {

struct ContactParams {
  double kn_per_meff = 0.0;       // k_n / m_eff = (pi/tc)^2 + gamma_n^2, 1/s^2
  double damping_per_meff = 0.0;  // 2 gamma_n, 1/s
  double ks_over_kn = 2.0 / 7.0;
  double mu = 0.0;  // Coulomb coefficient of this kind of contact
};

// Force on i (normal plus tangential) for one contact, in components: this is the innermost loop of
// every run, and plain doubles compile to straight-line scalar code where 3-vector expression
// templates would shuffle half-filled SIMD registers. `n` points from j to i, `delta` > 0 is the
// overlap, `v` the velocity of i relative to j at the contact point (rotation included), `zeta` the
// contact's tangential history (read and updated; unused when kFriction is false). Writes the total
// force on i to `f` and its tangential part to `ft` (the caller turns it into torques).
//
// T is double for one contact, or simd::Pack for several at once in SIMD lanes (the pair loop): the
// law has no branches, only selects, so every lane follows the same instructions.
template <bool kFriction, class T>
inline void ContactKernel(const ContactParams& p, const T n[3], T delta, T m_eff, const T v[3],
                          double dt, T zeta[3], T f[3], T ft[3]) {
  using simd::Abs;
  using simd::Select;
  using simd::Sqrt;
  const T vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
  // F_n = k_n delta - 2 gamma_n m_eff vn, with k_n = m_eff (k_n / m_eff).
  const T fn = m_eff * (p.kn_per_meff * delta - p.damping_per_meff * vn);
  f[0] = fn * n[0];
  f[1] = fn * n[1];
  f[2] = fn * n[2];
  if constexpr (kFriction) {
    T z0 = zeta[0], z1 = zeta[1], z2 = zeta[2];
    // Rotate the stored displacement into the current tangent plane, keeping its length: the
    // contact normal turns as the pair rolls and the spring must turn with it. Removing the normal
    // component zn shortens zeta by the factor sqrt(1 - zn^2/|zeta|^2); the length is restored by
    // dividing by it. Both this factor and the Coulomb cut below are written as selects, not
    // branches: the pair loop evaluates four contacts at once in SIMD lanes
    // (core/engine/force_compute.h), and a branch that goes either way at random (sliding or not)
    // would otherwise mispredict on every few contacts.
    const T zz = z0 * z0 + z1 * z1 + z2 * z2;
    const T zn = z0 * n[0] + z1 * n[1] + z2 * n[2];
    z0 -= zn * n[0];
    z1 -= zn * n[1];
    z2 -= zn * n[2];
    const T zp = z0 * z0 + z1 * z1 + z2 * z2;
    const T keep = Select(zp > 0.0, Sqrt(zz / zp), simd::Splat<T>(0.0));
    z0 *= keep;
    z1 *= keep;
    z2 *= keep;
    // Accumulate the tangential relative displacement of this step.
    z0 += (v[0] - vn * n[0]) * dt;
    z1 += (v[1] - vn * n[1]) * dt;
    z2 += (v[2] - vn * n[2]) * dt;
    const T ks = p.ks_over_kn * p.kn_per_meff * m_eff;
    T t0 = -ks * z0, t1 = -ks * z1, t2 = -ks * z2;
    const T limit = p.mu * Abs(fn);
    const T tt = t0 * t0 + t1 * t1 + t2 * t2;
    // Sliding (|F_t| > mu |F_n|): the force is cut to the Coulomb limit and the spring to the
    // length that holds exactly that force (zeta = -F_t / k_s), i.e. both scaled by the same
    // factor; a sticking contact is scaled by exactly 1.
    const T scale = Select(tt > limit * limit, limit / Sqrt(tt), simd::Splat<T>(1.0));
    t0 *= scale;
    t1 *= scale;
    t2 *= scale;
    z0 *= scale;
    z1 *= scale;
    z2 *= scale;
    zeta[0] = z0;
    zeta[1] = z1;
    zeta[2] = z2;
    ft[0] = t0;
    ft[1] = t1;
    ft[2] = t2;
    f[0] += t0;
    f[1] += t1;
    f[2] += t2;
  }
}

}  // namespace dem
