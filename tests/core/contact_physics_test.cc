// Contact physics that no other test pins: the tangential history turned into the new tangent
// plane (against its analytic answer), the stick-phase frequency set by k_s (sphere on a plane,
// sphere on sphere), and the rough wall's motion (a resting particle is carried at Omega x r; the
// bed rises on the side the sign of Omega predicts, for the rough wall as for the smooth one).
// Each was checked to fail when the piece it pins is broken (see the comments).
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "core/engine/contact_law.h"
#include "core/engine/rough_wall.h"
#include "core/engine/simd.h"
#include "core/engine/species.h"
#include "core/engine/world.h"
#include "core/scene/rough_wall_generator.h"
#include "core/scene/scene_builder.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

// ---- (a) History turned into the new tangent plane ------------------------------------------

// Rotation by angle a about x.
Vec3 Rx(double a, const Vec3& v) {
  const double c = std::cos(a), s = std::sin(a);
  return Vec3(v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]);
}

struct TurnedHistory {
  std::vector<Vec3> zeta;  // after each call
  std::vector<Vec3> ft;
};

// A contact whose pair turns rigidly about x by dtheta per step, with no relative velocity at the
// contact point (the two bodies rotate together: no sliding, no approach), so the kernel only has
// to carry the stored spring along with the normal n_k = Rx(k dtheta) n0. T is double, or
// simd::Pack with the same contact in every lane (the pair loop's instantiation).
template <class T>
TurnedHistory TurnRigidly(const Vec3& zeta0, double dtheta, int steps) {
  Species s;
  const ContactParams params = WallContactParams(s);
  const double m = SphereMass(s.density, 0.004);
  // Overlap deep enough that the spring sticks: k_s |zeta| < mu k_n delta (k_s = 2/7 k_n).
  const double delta = 4.0 * zeta0.norm();
  auto splat = [](double x) {
    if constexpr (std::is_same_v<T, double>) {
      return x;
    } else {
      return simd::Splat<T>(x);
    }
  };
  T zeta[3] = {splat(zeta0[0]), splat(zeta0[1]), splat(zeta0[2])};
  const T v[3] = {splat(0.0), splat(0.0), splat(0.0)};
  TurnedHistory out;
  for (int k = 1; k <= steps; ++k) {
    const Vec3 nk = Rx(k * dtheta, Vec3::UnitZ());
    const T n[3] = {splat(nk[0]), splat(nk[1]), splat(nk[2])};
    T f[3], ft[3];
    ContactKernel<true>(params, n, splat(delta), splat(m), v, 2e-6, zeta, f, ft);
    if constexpr (std::is_same_v<T, double>) {
      out.zeta.emplace_back(zeta[0], zeta[1], zeta[2]);
      out.ft.emplace_back(ft[0], ft[1], ft[2]);
    } else {
      for (int l = 1; l < simd::kLanes; ++l) {  // every lane the same contact, the same answer
        EXPECT_EQ(zeta[0][l], zeta[0][0]);
        EXPECT_EQ(zeta[1][l], zeta[1][0]);
        EXPECT_EQ(zeta[2][l], zeta[2][0]);
      }
      out.zeta.emplace_back(zeta[0][0], zeta[1][0], zeta[2][0]);
      out.ft.emplace_back(ft[0][0], ft[1][0], ft[2][0]);
    }
  }
  return out;
}

// The kernel carries zeta into the new plane by projecting out its normal part and restoring its
// length. For a spring in the plane of the rotation (zeta0 along y, n turning about x) the
// projection of zeta_{k-1} onto the plane normal to n_k lies along Rx(k dtheta) y, so the answer is
// exactly the rigid rotation zeta_k = Rx(k dtheta) zeta0, to rounding: the length kept, the angle
// to n kept (90 degrees), the force F_t = -k_s zeta turning with it. 1000 steps of 1 mrad (4 mm
// spheres rolling over each other at 2 m/s turn their normal by 1 mrad a step at dt = 2e-6).
// Breaking it: without the projection zeta stays zeta0 (error 2 sin(1/2) = 0.96 of |zeta|); without
// the length restored it shrinks by cos(dtheta)^1000, 5e-4 of |zeta|; both fail the 1e-11 below.
TEST(ContactPhysicsTest, HistoryTurnsWithTheNormalInThePlaneOfRotation) {
  const double L = 2e-6, dtheta = 1e-3;
  const int steps = 1000;
  const Vec3 zeta0(0.0, L, 0.0);
  const Species s;
  const double ks =
      s.tangential_stiffness_ratio * SphereMass(s.density, 0.004) * StiffnessPerReducedMass(s);
  for (bool pack : {false, true}) {
    const TurnedHistory h = pack ? TurnRigidly<simd::Pack>(zeta0, dtheta, steps)
                                 : TurnRigidly<double>(zeta0, dtheta, steps);
    double worst = 0.0, worst_force = 0.0;
    for (int k = 1; k <= steps; ++k) {
      const Vec3 want = Rx(k * dtheta, zeta0);
      worst = std::max(worst, (h.zeta[k - 1] - want).norm() / L);
      worst_force = std::max(worst_force, (h.ft[k - 1] + ks * want).norm() / (ks * L));
    }
    const Vec3 nN = Rx(steps * dtheta, Vec3::UnitZ());
    std::printf(
        "%s: |zeta - Rx(theta) zeta0| / |zeta0| <= %.3e, force %.3e; after 1 rad: "
        "|zeta|/L - 1 = %.3e, zeta.n / L = %.3e\n",
        pack ? "Pack" : "double", worst, worst_force, h.zeta.back().norm() / L - 1.0,
        h.zeta.back().dot(nN) / L);
    EXPECT_LT(worst, 1e-11);
    EXPECT_LT(worst_force, 1e-11);
  }
}

// A spring with a part along the rotation axis: zeta0 = L (cos psi0 x + sin psi0 y). The axis part
// needs no turning, the in-plane part does; the projection turns it but shortens it by cos(dtheta)
// before the length is restored, so the angle psi from the axis obeys tan psi_k = tan psi_{k-1}
// cos(dtheta): the exact answer of the scheme is zeta_k = L (cos psi_k x + sin psi_k Rx(k dtheta)
// y) with tan psi_k = tan psi0 cos(dtheta)^k. It departs from the rigid rotation Rx(theta) zeta0
// by L |psi_k - psi0| ~ L sin psi0 cos psi0 theta dtheta / 2 (second order in the step: 2.2e-4 L
// after 1 rad), and keeps |zeta| = L and zeta . n = 0 exactly.
TEST(ContactPhysicsTest, HistoryTurnsWithTheNormalObliqueSpring) {
  const double L = 2e-6, dtheta = 1e-3, psi0 = kPi / 3.0;
  const int steps = 1000;
  const Vec3 zeta0 = L * Vec3(std::cos(psi0), std::sin(psi0), 0.0);
  const TurnedHistory h = TurnRigidly<double>(zeta0, dtheta, steps);
  double worst_scheme = 0.0, worst_rigid = 0.0, worst_length = 0.0, worst_normal = 0.0;
  for (int k = 1; k <= steps; ++k) {
    const double psi = std::atan(std::tan(psi0) * std::pow(std::cos(dtheta), k));
    const Vec3 scheme =
        L * Vec3(std::cos(psi), 0.0, 0.0) + L * std::sin(psi) * Rx(k * dtheta, Vec3::UnitY());
    const Vec3& z = h.zeta[k - 1];
    worst_scheme = std::max(worst_scheme, (z - scheme).norm() / L);
    worst_rigid = std::max(worst_rigid, (z - Rx(k * dtheta, zeta0)).norm() / L);
    worst_length = std::max(worst_length, std::abs(z.norm() / L - 1.0));
    worst_normal = std::max(worst_normal, std::abs(z.dot(Rx(k * dtheta, Vec3::UnitZ()))) / L);
  }
  const double bound = std::sin(psi0) * std::cos(psi0) * steps * dtheta * dtheta / 2.0;
  std::printf(
      "oblique: vs scheme %.3e, vs rigid rotation %.3e (bound %.3e), length %.3e, "
      "normal part %.3e\n",
      worst_scheme, worst_rigid, bound, worst_length, worst_normal);
  EXPECT_LT(worst_scheme, 1e-11);
  EXPECT_LT(worst_rigid, 1.01 * bound);
  EXPECT_LT(worst_length, 1e-12);
  EXPECT_LT(worst_normal, 1e-12);
}

// ---- (b) k_s: the stick-phase frequency -----------------------------------------------------

struct StickOscillation {
  double omega;           // measured angular frequency, rad/s
  double amplitude;       // largest |contact-point velocity| over the last period, m/s
  double omega_analytic;  // sqrt(k_s / m_t)
  double omega_leapfrog;  // the same oscillator under the scheme: sin(w dt / 2) = omega dt / 2
  int crossings;
};

// A sphere resting on the plane z = 0 under gravity, at its static overlap m g / k_n (so the normal
// spring starts at rest and its dashpot stays idle), kicked along x with v0 well below the Coulomb
// limit, so the contact sticks. The spring zeta (along x) grows at the contact point's velocity
// u = v_x - r w_y, and its force -k_s zeta acts on v_x (1/m) and, through the torque, on r w_y
// (r^2/I), so
//   m_t d^2 zeta/dt^2 = -k_s zeta,  1/m_t = 1/m + r^2/I  (m_t = 2 m / 7 for I = m d^2 / 10),
// i.e. u = v0 cos(omega_t t) with omega_t = sqrt(k_s / m_t); there is no tangential damping in the
// model (SPEC, contact_law.h), so the amplitude stays v0. k_s = (k_s/k_n) k_n with k_n = m
// (k_n / m_eff) for a wall (m_eff = m), m and I from the SPEC's density and solid spheres.
// Steps `w` for 10.5 periods of the expected angular frequency, recording the zero crossings of
// u(), interpolated linearly between steps (where the sine is straight): they come every half
// period.
// `omega_exact`: the continuous frequency including any correction (default omega_analytic), the
// one the leapfrog's discrete frequency is computed from.
template <class U>
StickOscillation MeasureOscillation(World& w, double omega_analytic, double v0, U&& u_of,
                                    double omega_exact = 0.0) {
  StickOscillation out{};
  const double dt = w.dt();
  out.omega_analytic = omega_analytic;
  if (omega_exact == 0.0) omega_exact = omega_analytic;
  out.omega_leapfrog = 2.0 / dt * std::asin(0.5 * omega_exact * dt);
  const double period = 2.0 * kPi / omega_analytic;
  const int steps = static_cast<int>(10.5 * period / dt);
  std::vector<double> crossings;
  double u_prev = v0, t_prev = w.time();
  for (int s = 0; s < steps; ++s) {
    w.Step();
    const double u = u_of();
    const double t = w.time();
    if ((u_prev > 0.0) != (u > 0.0))
      crossings.push_back(t_prev + (t - t_prev) * u_prev / (u_prev - u));
    if (s >= steps - period / dt) out.amplitude = std::max(out.amplitude, std::abs(u));
    u_prev = u;
    t_prev = t;
  }
  out.crossings = static_cast<int>(crossings.size());
  if (crossings.size() >= 2)
    out.omega = kPi * (crossings.size() - 1) / (crossings.back() - crossings.front());
  return out;
}

void PrintOscillation(const StickOscillation& o, double v0) {
  std::printf(
      "%d zero crossings, omega_t = %.2f rad/s, sqrt(k_s/m_t) = %.2f rad/s, ratio %.6f (to the "
      "leapfrog's: 1 %+.1e); amplitude after 10 periods %.6f v0\n",
      o.crossings, o.omega, o.omega_analytic, o.omega / o.omega_analytic,
      o.omega / o.omega_leapfrog - 1.0, o.amplitude / v0);
}

StickOscillation StickOnPlane(double ks_over_kn) {
  WorldConfig c;
  c.species.tangential_stiffness_ratio = ks_over_kn;
  c.threads = 1;
  World w(c);
  w.AddPlaneWall(Vec3::Zero(), Vec3::UnitZ());
  const double d = 0.004, g = 9.81;
  const double kn_per_m = StiffnessPerReducedMass(c.species);
  const double v0 = 1e-4;  // Coulomb limit: (k_s/k_n) m w0 v0 < mu m g for v0 < 7.6e-4 m/s here
  w.AddParticle(Vec3(0, 0, 0.5 * d - g / kn_per_m), Vec3(v0, 0, 0), d);
  const double m = SphereMass(c.species.density, d), inertia = 0.1 * m * d * d, r = 0.5 * d;
  const double ks = ks_over_kn * m * kn_per_m;
  const double m_t = 1.0 / (1.0 / m + r * r / inertia);  // 2 m / 7 for a solid sphere
  const Particles& p = w.particles();
  const StickOscillation out = MeasureOscillation(
      w, std::sqrt(ks / m_t), v0, [&] { return p.v[0][0] - p.radius[0] * p.w[0][1]; });
  std::printf("plane, k_s/k_n = %.4f: ", ks_over_kn);
  PrintOscillation(out, v0);
  return out;
}

// The checks of both stick-phase tests, for a contact set slipping at v0: the frequency within
// 0.1% of sqrt(k_s / m_t) and 1e-6 of the leapfrog's, the amplitude within 1% of v0, and at
// k_s = 2/7 k_n the frequency within 0.1% of sqrt(k_n / m_eff).
testing::AssertionResult StickFrequencyHolds(const StickOscillation& o, double ratio, double v0) {
  const double w0 = std::sqrt(StiffnessPerReducedMass(Species{}));
  const bool ok = std::abs(o.omega / o.omega_analytic - 1.0) <= 1e-3 &&
                  std::abs(o.omega / o.omega_leapfrog - 1.0) <= 1e-6 &&
                  std::abs(o.amplitude / v0 - 1.0) <= 0.01 &&
                  (ratio != 2.0 / 7.0 || std::abs(o.omega - w0) <= 1e-3 * w0);
  return (ok ? testing::AssertionSuccess() : testing::AssertionFailure())
         << "k_s/k_n = " << ratio << ": omega / analytic " << o.omega / o.omega_analytic
         << ", / leapfrog " << o.omega / o.omega_leapfrog << ", amplitude / v0 " << o.amplitude / v0
         << ", omega " << o.omega << " against sqrt(k_n / m_eff) " << w0;
}

// Within 0.1% of sqrt(k_s / m_t), far from the sqrt(2) of a doubled k_s: the step (omega dt =
// 0.063 at tc/50) shifts the frequency by (omega dt)^2 / 24 = 1.6e-4, since the spring integrates
// the half-step velocity (a leapfrog, whose frequency solves sin(w dt / 2) = omega dt / 2); against
// that discrete frequency the measurement agrees to 1e-7 (the crossings are interpolated
// linearly where the sine is straight). The SPEC's ratio 2/7 gives the normal frequency
// sqrt(k_n / m) = 3.14e4 rad/s; another ratio (0.5) checks that the engine uses the species'
// ratio rather than a 2/7 of its own. The amplitude stays v0 (no tangential damping; the 1e-2
// allows the scheme's (omega dt)^2 / 2 = 0.2%): a dashpot like the normal one would leave 5%.
TEST(ContactPhysicsTest, StickPhaseFrequencyIsSqrtKsOverTangentialMass) {
  for (double ratio : {2.0 / 7.0, 0.5}) {
    EXPECT_TRUE(StickFrequencyHolds(StickOnPlane(ratio), ratio, 1e-4));
  }
}

// The same between two bed spheres (the pair loop, its SIMD kernel, m_eff and both torques):
// spheres of 4 and 5 mm stacked along z between two frictionless planes and pressed together with
// no gravity, every overlap at the balance of one compressive force F (delta = F / k_n of each
// contact; the pair's k_n = m_eff (k_n / m_eff)), so nothing moves along z. The contact is set
// slipping along x at u0 = v0; the planes exert no tangential force, so only the pair's spring
// acts, on the relative velocity of the two contact points u = v_Ax - v_Bx + r_A w_Ay + r_B w_By:
//   1/m_t = 1/m_A + 1/m_B + r_A^2/I_A + r_B^2/I_B = (7/2) / m_eff  (solid spheres),
// so omega_t = sqrt(k_s / m_t) = sqrt(k_n / m_eff) for k_s = 2/7 k_n, whatever the two sizes.
StickOscillation StickBetweenSpheres(double ks_over_kn) {
  WorldConfig c;
  c.species.tangential_stiffness_ratio = ks_over_kn;
  c.species.wall_friction = 0.0;
  c.gravity = Vec3::Zero();
  c.threads = 1;
  World w(c);
  const double da = 0.004, db = 0.005, ra = 0.5 * da, rb = 0.5 * db;
  const double ma = SphereMass(c.species.density, da), mb = SphereMass(c.species.density, db);
  const double m_eff = ma * mb / (ma + mb), kn_per_m = StiffnessPerReducedMass(c.species);
  const double force = m_eff * kn_per_m * 1e-6;  // pair overlap 1 um
  const double za = ra - force / (ma * kn_per_m);
  const double zb = za + ra + rb - force / (m_eff * kn_per_m);
  const double top = zb + rb - force / (mb * kn_per_m);
  w.AddPlaneWall(Vec3::Zero(), Vec3::UnitZ());
  w.AddPlaneWall(Vec3(0, 0, top), -Vec3::UnitZ());
  // u0 = v0, 2/7 of it from the centres' relative velocity and 5/7 from the spins: the spring takes
  // back 2/7 of u0 from the centres on average (k_s (1/m_A + 1/m_B) / omega_t^2 = 2/7), so they
  // do not drift apart (kicked by v0 alone they would roll over each other at 5/7 v0, 1.4 um in
  // the run, tilting the normal by 3e-4 rad) and the tilt stays in the linear regime below.
  const double v0 = 1e-3;  // spring force at most k_s v0 / omega_t = 0.01 of mu F: sticks
  const double spin = 5.0 / 7.0 * v0 / 2.0;  // r_A w_Ay = r_B w_By
  w.AddParticle(Vec3(0, 0, za), Vec3(2.0 / 7.0 * v0, 0, 0), da, Vec3(0, spin / ra, 0));
  w.AddParticle(Vec3(0, 0, zb), Vec3::Zero(), db, Vec3(0, spin / rb, 0));
  const double ks = ks_over_kn * m_eff * kn_per_m;
  const double inv_mt =
      1.0 / ma + 1.0 / mb + ra * ra / (0.1 * ma * da * da) + rb * rb / (0.1 * mb * db * db);
  // The compressed stack is slightly unstable: a relative shift X of the centres tilts the normal
  // by X / L (L = r_A + r_B) and F then pushes them further apart, a negative stiffness F / L on
  // the centres' relative motion. With a = 1/m_eff (the centres' share of 1/m_t) the stick mode
  // obeys
  //   omega^2 = k_s / m_t - (F / L) a^2 m_t,
  // 6.3e4 / s^2 less here, i.e. the frequency 3.2e-5 low at k_s = 2/7 k_n (1.8e-5 at 0.5, measured
  // both, before this term was counted; the other mode is the slow buckling of the stack).
  const double softening = force / (ra + rb) / (m_eff * m_eff * inv_mt);
  const Particles& p = w.particles();
  const StickOscillation out = MeasureOscillation(
      w, std::sqrt(ks * inv_mt), v0,
      [&] {
        const size_t a = p.id[0] == 0 ? 0 : 1, b = 1 - a;  // arrays may be sorted by cell
        return p.v[a][0] - p.v[b][0] + p.radius[a] * p.w[a][1] + p.radius[b] * p.w[b][1];
      },
      std::sqrt(ks * inv_mt - softening));
  std::printf("pair, k_s/k_n = %.4f: ", ks_over_kn);
  PrintOscillation(out, v0);
  // The stack stayed put along z (the overlaps balanced) and stacked.
  EXPECT_LT(std::abs(p.v[0][2]) + std::abs(p.v[1][2]), 1e-3 * v0);
  const double apart = std::abs(p.x[0][0] - p.x[1][0]);
  std::printf("  centres %.2e m apart along x after the run\n", apart);
  EXPECT_LT(apart, 1e-8);
  return out;
}

// As on the plane: 0.1% of sqrt(k_s / m_t), 1e-6 of the leapfrog's frequency of the corrected
// omega (measured 4e-8). A torque on j computed with r_i as its arm gave 0.976.
TEST(ContactPhysicsTest, StickPhaseFrequencyBetweenTwoSpheres) {
  for (double ratio : {2.0 / 7.0, 0.5}) {
    EXPECT_TRUE(StickFrequencyHolds(StickBetweenSpheres(ratio), ratio, 1e-3));
  }
}

// ---- (c) The rough wall's motion ------------------------------------------------------------

constexpr double kRpmToRadPerS = 2.0 * kPi / 60.0;

// Centre of a sphere touching three wall spheres (centres p1, p2, p3) at centre distance s, on the
// tumbler's side of them (the solution nearer the origin).
bool Pocket(const Vec3& p1, const Vec3& p2, const Vec3& p3, double s, Vec3* x) {
  const Vec3 a = p1 - p3, b = p2 - p3, axb = a.cross(b);
  const Vec3 cc =
      p3 + (a.squaredNorm() * b - b.squaredNorm() * a).cross(axb) / (2.0 * axb.squaredNorm());
  const double h2 = s * s - (cc - p3).squaredNorm();
  if (!(h2 > 0.0)) return false;
  const Vec3 u = axb.normalized() * std::sqrt(h2);
  const Vec3 up = cc + u, down = cc - u;
  *x = up.norm() < down.norm() ? up : down;
  return true;
}

// The stable pocket of the wall nearest the bottom (0, 0, -R): a sphere touching three wall
// spheres and no other, whose three contact normals can hold it against gravity (-z).
Vec3 BottomPocket(const std::vector<Vec3>& centres, double s) {
  std::vector<Vec3> near;
  for (const Vec3& c : centres)
    if (c.z() < 0.0 && std::hypot(c.x(), c.y()) < 2.0 * s) near.push_back(c);
  Vec3 best = Vec3::Constant(std::nan(""));
  double best_off = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < near.size(); ++i) {
    for (size_t j = i + 1; j < near.size(); ++j) {
      for (size_t k = j + 1; k < near.size(); ++k) {
        Vec3 x;
        if (!Pocket(near[i], near[j], near[k], s, &x)) continue;
        bool clear = true;
        for (const Vec3& c : centres) clear = clear && (c - x).norm() >= s * (1.0 - 1e-9);
        if (!clear) continue;
        Eigen::Matrix3d normals;
        normals << (x - near[i]).normalized(), (x - near[j]).normalized(),
            (x - near[k]).normalized();
        const Vec3 weights = normals.colPivHouseholderQr().solve(Vec3::UnitZ());
        if (weights.minCoeff() <= 0.0) continue;  // gravity would roll it out
        const double off = std::hypot(x.x(), x.y());
        if (off < best_off) {
          best_off = off;
          best = x;
        }
      }
    }
  }
  return best;
}

// One particle at rest in the tumbler's frame, in the pocket of the rough wall nearest the bottom
// of a tumbler turning at 2 rpm: started touching its three wall spheres, moving with the tumbler
// (v = Omega x x, w = Omega). After 10 ms, in which the settling onto its static overlaps rings
// down (normal dashpots, 1/gamma_n = 0.7 ms), it must still move as a rigid part of the tumbler,
// v = Omega x x and w = Omega (measured from 10 to 20 ms: within 4e-4 and 5e-4 Omega R), and stay
// in its pocket. Both velocities are compared on the scale of the wall speed Omega R: a contact law
// that saw the wall spheres at rest or moving backwards makes the contacts slide, and the particle
// spins at ~Omega R / r (20 Omega here) while the pocket's geometry still carries it along
// (measured with the wall velocity zeroed: 0.47 and 1.3 Omega R; reversed: 0.93 and 2.6).
TEST(ContactPhysicsTest, RestingParticleIsCarriedByTheRoughWall) {
  WorldConfig c;
  c.threads = 1;
  World w(c);
  const double R = 0.04, dw = 0.004, d = 0.004;
  const std::vector<Vec3> centres = GenerateRoughWallCentres(R + 0.5 * dw, dw, 11);
  const Vec3 x0 = BottomPocket(centres, 0.5 * (d + dw));
  ASSERT_TRUE(x0.allFinite());
  w.SetRoughWall(std::make_shared<RoughWall>(centres, dw, 0.5 * d + 0.5 * dw + 0.2 * d), R);
  const double omega = 2.0 * kRpmToRadPerS;
  const Vec3 Omega(omega, 0.0, 0.0);
  w.AddParticle(x0, Omega.cross(x0), d, Omega);
  w.SetTumblerAngularVelocity(omega);
  w.Run(static_cast<int64_t>(0.01 / c.dt));
  const Particles& p = w.particles();
  const double scale = omega * R;
  double worst_v = 0.0, worst_w = 0.0;
  for (int s = 0; s < static_cast<int>(0.01 / c.dt); ++s) {
    w.Step();
    worst_v = std::max(worst_v, (p.v[0] - Omega.cross(p.x[0])).norm() / scale);
    worst_w = std::max(worst_w, p.radius[0] * (p.w[0] - Omega).norm() / scale);
  }
  // Where it is in the tumbler's frame (turned back by the wall angle), against where it started.
  const Vec3 in_tumbler = Rx(-w.tumbler_angle(), p.x[0]);
  const double moved = (in_tumbler - x0).norm();
  std::printf(
      "carried particle at (%.2f, %.2f, %.2f) mm: |v - Omega x x| <= %.2e Omega R, "
      "r |w - Omega| <= %.2e Omega R, moved %.2e d in the tumbler frame while the wall "
      "moved %.2e d\n",
      x0.x() * 1e3, x0.y() * 1e3, x0.z() * 1e3, worst_v, worst_w, moved / d,
      w.tumbler_angle() * R / d);
  EXPECT_LT(std::hypot(x0.x(), x0.y()), 0.1 * R);  // near the bottom
  EXPECT_LT(worst_v, 0.01);
  EXPECT_LT(worst_w, 0.01);
  EXPECT_LT(moved, 1e-3 * d);
}

struct BedShift {
  double plus, minus;  // centre-of-mass y after turning at +Omega, -Omega, minus the settled one, m
  double rigid;        // the same for the settled bed turned rigidly by Omega t, at +Omega
};

// A coarse small bed (R = 4 cm, d = 6 mm, 284 particles; soft contacts tc = 2e-4 s at tc/20) that
// settles at rest for 0.12 s and is then turned for 0.1 s at +-30 rpm from the same settled state
// (World copies). The wall drags the bed up on the side towards which its bottom moves: Omega about
// +x moves the bottom (0, 0, -R) at Omega x (-R z) = +Omega R y, so the centre of mass shifts to
// y > 0 for Omega > 0 and to y < 0 for Omega < 0 (SPEC "Geometry and frame"). In 0.1 s the wall
// turns by 18 degrees, less than the angle at which the flat settled surface would avalanche, so a
// wall that grips the bed turns it nearly as a solid: the shift is close to that of the settled
// centre of mass turned rigidly by Omega t.
BedShift TurnBed(double roughness) {
  SimConfig c;
  c.tumbler_radius = 0.04;
  c.d = 0.006;
  c.fill = 0.2;
  c.roughness = roughness;
  c.collision_time = 2e-4;
  c.dt_fraction = 20.0;
  c.seed = 3;
  StatusOr<Scene> scene = BuildScene(c, 1);
  EXPECT_TRUE(scene.ok()) << scene.status().message();
  if (!scene.ok()) return {0.0, 0.0, 0.0};
  World& w = *scene->world;
  auto centre_of_mass = [](const World& world) {  // equal densities: mass-weighted
    Vec3 sum = Vec3::Zero();
    double mass = 0.0;
    for (size_t i = 0; i < world.particles().size(); ++i) {
      sum += world.particles().mass[i] * world.particles().x[i];
      mass += world.particles().mass[i];
    }
    return Vec3(sum / mass);
  };
  w.Run(static_cast<int64_t>(0.12 / c.dt()));
  const Vec3 settled = centre_of_mass(w);
  const double omega = 30.0 * kRpmToRadPerS, T = 0.1;
  BedShift out{};
  out.rigid = Rx(omega * T, settled).y() - settled.y();
  for (int sign : {1, -1}) {
    World turned = w;
    turned.SetTumblerAngularVelocity(sign * omega);
    turned.Run(static_cast<int64_t>(T / c.dt()));
    (sign > 0 ? out.plus : out.minus) = centre_of_mass(turned).y() - settled.y();
  }
  std::printf(
      "%s wall, %zu particles: settled centre of mass (y, z) = (%.3f, %.3f) mm; after "
      "0.1 s at +30 rpm %+.3f mm, at -30 rpm %+.3f mm (rigid turn: +-%.3f mm)\n",
      roughness > 0.0 ? "rough" : "smooth", w.particles().size(), settled.y() * 1e3,
      settled.z() * 1e3, out.plus * 1e3, out.minus * 1e3, out.rigid * 1e3);
  return out;
}

// Measured: 0.89 to 0.90 (smooth) and 0.93 to 0.94 (rough) of the rigid turn, on the side of
// Omega. A rough wall whose contacts saw its spheres at rest (they still push the bed along) gave
// 0.32; one whose contacts saw them move backwards, -0.19 (the bed rose on the wrong side).
TEST(ContactPhysicsTest, BedRisesOnTheSameSideWithRoughAndSmoothWalls) {
  for (double roughness : {0.0, 0.006}) {
    const BedShift s = TurnBed(roughness);
    ASSERT_GT(s.rigid, 0.0);
    EXPECT_GT(s.plus, 0.75 * s.rigid) << "roughness " << roughness;
    EXPECT_LT(s.minus, -0.75 * s.rigid) << "roughness " << roughness;
    EXPECT_LT(std::abs(s.plus), 1.05 * s.rigid) << "roughness " << roughness;
    EXPECT_LT(std::abs(s.minus), 1.05 * s.rigid) << "roughness " << roughness;
  }
}

}  // namespace
}  // namespace dem
