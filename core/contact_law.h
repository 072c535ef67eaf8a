// The contact law of the paper (section "DEM Simulations") as a small stateless kernel, in the manner of
// LAMMPS GRANULAR: a parameter struct plus an inline function of the contact geometry and the
// contact's history. Particle-particle and particle-wall contacts (smooth sphere, plane, rough-wall
// particle) all call the same kernel; a wall is a body of infinite mass, so m_eff = m_i there.
//
// Normal force (linear spring-dashpot)
//   F_n = [k_n delta - 2 gamma_n m_eff (v_ij . n)] n,   n the unit vector from j to i,
//   v_ij the relative velocity of i with respect to j at the contact point, delta the overlap,
//   m_eff = m_i m_j / (m_i + m_j), gamma_n = -ln(e) / tc, k_n = m_eff [(pi / tc)^2 + gamma_n^2].
//
// Why e and tc come out exactly. With delta' = -(v_ij . n) the overlap of an isolated pair obeys
//   m_eff delta'' = -k_n delta - 2 gamma_n m_eff delta',  i.e.  delta'' + 2 gamma_n delta' + w0^2 delta = 0
// with w0^2 = k_n / m_eff = (pi / tc)^2 + gamma_n^2. This is an under-damped oscillator of frequency
// w = sqrt(w0^2 - gamma_n^2) = pi / tc, whatever the masses: starting at delta = 0 with approach speed v0,
//   delta(t) = (v0 / w) exp(-gamma_n t) sin(w t),
// which returns to zero at t = pi / w = tc (the contact duration), with separation speed
// v0 exp(-gamma_n tc) = v0 e (the restitution). Both hold only if the force follows the linear law until
// delta = 0, including the short attractive phase at the end of the contact where the dashpot outweighs
// the spring; clipping F_n at zero would end the contact early and raise e. So the kernel does not clip.
// Because k_n is per pair (through m_eff), every contact lasts tc, which is what makes dt = tc / 50 a
// uniform resolution; the paper's quoted k_n = 7.32e4 N/m is the nominal pair (see NominalStiffness).
//
// Tangential force (Cundall-Strack spring with a Coulomb limit, no tangential damping)
//   zeta = integral of the relative tangential velocity at the contact point since first contact,
//   kept in the current tangent plane (rotated with the contact, magnitude preserved),
//   F_t = -k_s zeta, truncated to |F_t| <= mu |F_n|; while sliding zeta = -F_t / k_s so that the spring
//   holds exactly the Coulomb force. This is the paper's F_t = -min(mu |F_n|, k_s |zeta|) sgn(V_s).
//   k_s is not given in the paper: k_s = (2/7) k_n. For solid spheres the tangential motion of the
//   contact point has effective mass (2/7) m_eff (translation plus rotation, I = m d^2 / 10), so this
//   choice gives the stick phase the same undamped frequency w0 as the normal motion, and the same time
//   step resolves both. It is also what the LAMMPS peer inputs use.
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace dem {

struct ContactParams {
  double kn_per_meff = 0.0;       // k_n / m_eff = (pi/tc)^2 + gamma_n^2, 1/s^2
  double damping_per_meff = 0.0;  // 2 gamma_n, 1/s
  double ks_over_kn = 2.0 / 7.0;
  double mu = 0.0;                // Coulomb coefficient of this kind of contact
};

// Force on i (normal plus tangential) for one contact. `n` points from j to i, `delta` > 0 is the
// overlap, `v_rel` the velocity of i relative to j at the contact point (rotation included),
// `zeta` the contact's tangential history (read and updated; unused when kFriction is false) and
// `f_tangential` receives the tangential part, which the caller turns into torques.
template <bool kFriction>
inline Eigen::Vector3d ContactForce(const ContactParams& p, const Eigen::Vector3d& n, double delta,
                                    double m_eff, const Eigen::Vector3d& v_rel, double dt,
                                    Eigen::Vector3d* zeta, Eigen::Vector3d* f_tangential) {
  const double kn = m_eff * p.kn_per_meff;
  const double vn = v_rel.dot(n);
  const double fn = kn * delta - p.damping_per_meff * m_eff * vn;
  Eigen::Vector3d f = fn * n;
  if constexpr (kFriction) {
    // Rotate the stored displacement into the current tangent plane, keeping its length: the contact
    // normal turns as the pair rolls and the spring must turn with it.
    Eigen::Vector3d z = *zeta;
    const double z2 = z.squaredNorm();
    if (z2 > 0.0) {
      z -= z.dot(n) * n;
      const double zp2 = z.squaredNorm();
      z = (zp2 > 0.0) ? Eigen::Vector3d(z * std::sqrt(z2 / zp2)) : Eigen::Vector3d::Zero();
    }
    z += (v_rel - vn * n) * dt;
    const double ks = p.ks_over_kn * kn;
    Eigen::Vector3d ft = -ks * z;
    const double limit = p.mu * std::abs(fn);
    const double ft2 = ft.squaredNorm();
    if (ft2 > limit * limit) {  // sliding: the spring is held at the Coulomb force
      ft *= limit / std::sqrt(ft2);
      z = ft * (-1.0 / ks);
    }
    *zeta = z;
    *f_tangential = ft;
    f += ft;
  }
  return f;
}

}  // namespace dem
