// Analytic checks of the contact law through the whole engine (World: force compute + Velocity
// Verlet): binary collisions against the exact restitution e and duration tc, for equal and unequal
// sizes and for both kinds of wall; the Coulomb limit in an oblique sliding impact; rolling and
// sliding down an incline.
#include <cmath>
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "core/engine/rough_wall.h"
#include "core/engine/world.h"
#include "core/run/collision_probe.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

constexpr double kTc = 1e-4;
constexpr double kE = 0.87;

WorldConfig NoGravity(double dt_fraction = 50.0, double mu = 0.7) {
  WorldConfig c;
  c.species.restitution = kE;
  c.species.collision_time = kTc;
  c.species.friction = mu;
  c.species.wall_friction = mu;
  c.dt = kTc / dt_fraction;
  c.gravity = Vec3::Zero();
  c.threads = 1;
  return c;
}

struct Collision {
  double restitution;      // mean over the contact phases
  double max_restitution;  // worst phase
  double duration;
};

// Through the same probe RunSimulation uses before a job's first step (core/run/collision_probe.h).
Collision HeadOnPair(double d1, double d2, double dt_fraction) {
  const ProbedCollision c =
      ProbeHeadOnCollision(NoGravity(dt_fraction).species, d1, d2, kTc / dt_fraction);
  return {c.restitution, c.max_restitution, c.duration_s};
}

TEST(ContactLawTest, HeadOnEqualSpheres) {
  const Collision c = HeadOnPair(0.004, 0.004, 50.0);
  std::printf("equal pair: e = %.6f (target %.6f), duration = %.6e s (target %.1e)\n",
              c.restitution, kE, c.duration, kTc);
  EXPECT_NEAR(c.restitution, kE, 0.005 * kE);
  EXPECT_NEAR(c.duration, kTc, 0.02 * kTc);
}

TEST(ContactLawTest, HeadOnUnequalSpheres) {
  // Mass ratio 3.4: k_n per pair keeps the duration at tc.
  const Collision c = HeadOnPair(0.004, 0.006, 50.0);
  std::printf("unequal pair: e = %.6f, duration = %.6e s\n", c.restitution, c.duration);
  EXPECT_NEAR(c.restitution, kE, 0.005 * kE);
  EXPECT_NEAR(c.duration, kTc, 0.02 * kTc);
}

TEST(ContactLawTest, CoarseStepMissesRestitution) {
  // Why the engine refuses dt_fraction < 10 at submission and, always, a step at which the probe
  // creates energy (StabilityGuard::CheckCollision): e depends on where in a step the contact
  // starts. At tc/3 the mean over the phases is still 0.89 but the worst phase rebounds faster than
  // it came (e > 1); at tc/2 even the mean does (measured 1.03: the bed heats up); at tc/10 every
  // phase is within 3%, at tc/50 (the paper) within 0.1% (tests above).
  const Collision coarse = HeadOnPair(0.004, 0.004, 3.0);
  const Collision coarser = HeadOnPair(0.004, 0.004, 2.0);
  const Collision fine = HeadOnPair(0.004, 0.004, 10.0);
  std::printf(
      "tc/3: e = %.4f (worst %.4f); tc/2: e = %.4f (worst %.4f); tc/10: e = %.4f (worst "
      "%.4f)\n",
      coarse.restitution, coarse.max_restitution, coarser.restitution, coarser.max_restitution,
      fine.restitution, fine.max_restitution);
  EXPECT_GT(coarse.max_restitution, 1.0);
  EXPECT_LT(coarse.restitution, 1.0);
  EXPECT_GT(coarser.restitution, 1.0);
  EXPECT_LT(std::abs(fine.max_restitution - kE), 0.05 * kE);
  EXPECT_LT(std::abs(fine.restitution - kE), 0.005 * kE);
  // The step of the balanced and fast presets (tc/10, core/scene/fidelity.cc): e = 0.870 on average
  // over the contact phases, 0.896 at the worst, and the contact lasts tc within 1.5%.
  EXPECT_LT(std::abs(fine.max_restitution - kE), 0.035 * kE);
  EXPECT_NEAR(fine.duration, kTc, 0.015 * kTc);
  // Finer steps (tc/25, tc/20): every phase within 1.5%.
  for (double steps : {25.0, 20.0}) {
    const Collision c = HeadOnPair(0.004, 0.004, steps);
    std::printf("tc/%.0f: e = %.4f (worst %.4f), duration = %.4f tc\n", steps, c.restitution,
                c.max_restitution, c.duration / kTc);
    EXPECT_LT(std::abs(c.restitution - kE), 0.005 * kE) << "tc/" << steps;
    EXPECT_LT(std::abs(c.max_restitution - kE), 0.015 * kE) << "tc/" << steps;
    EXPECT_NEAR(c.duration, kTc, 0.01 * kTc) << "tc/" << steps;
  }
}

TEST(ContactLawTest, HeadOnSmoothWall) {
  World w(NoGravity());
  const double R = 0.05, d = 0.004, v = 0.5;
  w.SetSmoothWall(R);
  w.AddParticle(Vec3(0, 0, -(R - 0.5 * d - 1e-4)), Vec3(0, 0, -v), d);
  auto gap = [&]() { return R - w.particles().x[0].norm() - w.particles().radius[0]; };
  const ContactTimes t = TimeContact(w, gap);
  const double t_in = t.closed_s, t_out = t.opened_s;
  const double e = w.particles().v[0][2] / v;
  std::printf("smooth wall: e = %.6f, duration = %.6e s\n", e, t_out - t_in);
  EXPECT_NEAR(e, kE, 0.005 * kE);
  EXPECT_NEAR(t_out - t_in, kTc, 0.02 * kTc);
}

TEST(ContactLawTest, HeadOnSingleWallParticle) {
  World w(NoGravity());
  const double R = 0.05, dw = 0.002, d = 0.004, v = 0.5;
  const Vec3 c(0, 0, -(R + 0.5 * dw));
  auto wall = std::make_shared<RoughWall>(std::vector<Vec3>{c}, dw, 0.5 * d + 0.5 * dw + 0.001);
  w.SetRoughWall(wall, R);
  w.AddParticle(Vec3(0, 0, -(R - 0.5 * d - 1e-4)), Vec3(0, 0, -v), d);
  auto gap = [&]() { return (w.particles().x[0] - c).norm() - 0.5 * (d + dw); };
  const ContactTimes t = TimeContact(w, gap);
  const double t_in = t.closed_s, t_out = t.opened_s;
  const double e = w.particles().v[0][2] / v;
  std::printf("wall particle: e = %.6f, duration = %.6e s\n", e, t_out - t_in);
  EXPECT_NEAR(e, kE, 0.005 * kE);
  EXPECT_NEAR(t_out - t_in, kTc, 0.02 * kTc);
  EXPECT_EQ(w.wall_particle_count(), 1u);
}

// Impulses of one impact with a large tangential velocity, so the contact slides throughout: the
// tangential impulse is mu times the normal impulse.
TEST(ContactLawTest, ObliqueSlidingImpactOnPlane) {
  const double mu = 0.3, d = 0.004;
  World w(NoGravity(50.0, mu));
  w.AddPlaneWall(Vec3::Zero(), Vec3::UnitZ());
  const Vec3 v0(2.0, 0.0, -0.5);
  w.AddParticle(Vec3(0, 0, 0.5 * d + 1e-4), v0, d);
  auto gap = [&]() { return w.particles().x[0][2] - w.particles().radius[0]; };
  const ContactTimes t = TimeContact(w, gap);
  ASSERT_GT(t.opened_s, t.closed_s);  // the impact ended within the steps given
  const Vec3 dp = w.particles().mass[0] * (w.particles().v[0] - v0);
  const double ratio = -dp[0] / dp[2];
  std::printf("sliding impact on plane: J_t / J_n = %.6f (mu = %.2f)\n", ratio, mu);
  EXPECT_NEAR(ratio, mu, 0.01 * mu);
  EXPECT_NEAR(dp[1], 0.0, 1e-12);
  // The friction torque spun the sphere up in the sense of rolling (+y for motion along +x).
  EXPECT_GT(w.particles().w[0][1], 0.0);
}

TEST(ContactLawTest, ObliqueSlidingImpactBetweenSpheres) {
  const double mu = 0.3, d = 0.004;
  World w(NoGravity(50.0, mu));
  // Sphere 1 slides along +y past sphere 0 while closing along x; they meet near y = 0.
  const Vec3 v0(-0.5, 4.0, 0.0);
  w.AddParticle(Vec3(0, 0, 0), Vec3::Zero(), d);
  w.AddParticle(Vec3(d + 1e-4, -8e-4, 0), v0, d);
  // The normal turns by ~0.1 rad while the spheres slide past each other, so the impulse is summed
  // step by step in the frame of the current normal.
  double jn = 0.0, jt = 0.0;
  int contact_steps = 0;
  Vec3 v_prev = v0;
  for (int s = 0; s < 2000; ++s) {
    w.Step();
    const Particles& p = w.particles();
    const int k = p.id[0] == 1 ? 0 : 1;
    const Vec3 n = (p.x[k] - p.x[1 - k]).normalized();
    const Vec3 dp = p.mass[k] * (p.v[k] - v_prev);
    v_prev = p.v[k];
    if (dp.squaredNorm() == 0.0) continue;
    ++contact_steps;
    jn += dp.dot(n);
    jt += (dp - dp.dot(n) * n).norm();
  }
  const double ratio = jt / jn;
  std::printf("sliding impact between spheres: J_t / J_n = %.6f (mu = %.2f), %d steps\n", ratio, mu,
              contact_steps);
  EXPECT_GT(contact_steps, 40);
  EXPECT_NEAR(ratio, mu, 0.01 * mu);
}

// A sphere released on a 20 degree incline (plane z = 0, gravity tilted by 20 degrees).
double InclineAcceleration(double mu, double* slip_ratio) {
  const double theta = 20.0 * kPi / 180.0;
  WorldConfig c = NoGravity(50.0, mu);
  c.gravity = 9.81 * Vec3(std::sin(theta), 0.0, -std::cos(theta));
  World w(c);
  w.AddPlaneWall(Vec3::Zero(), Vec3::UnitZ());
  const double d = 0.004;
  const double m = SphereMass(c.species.density, d);
  const double delta0 = m * 9.81 * std::cos(theta) / (m * StiffnessPerReducedMass(c.species));
  w.AddParticle(Vec3(0, 0, 0.5 * d - delta0), Vec3::Zero(), d);
  const double T = 0.05;
  w.Run(static_cast<int64_t>(std::llround(T / c.dt)));
  const Particles& p = w.particles();
  *slip_ratio = p.w[0][1] * p.radius[0] / p.v[0][0];
  return p.v[0][0] / w.time();
}

TEST(ContactLawTest, InclineRollsWithoutSlip) {
  double slip;
  const double a = InclineAcceleration(0.7, &slip);
  const double expected = 5.0 / 7.0 * 9.81 * std::sin(20.0 * kPi / 180.0);
  std::printf("incline mu=0.7: a = %.6f m/s^2 (5/7 g sin = %.6f), omega r / v = %.6f\n", a,
              expected, slip);
  EXPECT_NEAR(a, expected, 0.01 * expected);
  EXPECT_NEAR(slip, 1.0, 0.01);
}

TEST(ContactLawTest, InclineSlidesBelowTheRollingFriction) {
  const double mu = 0.05;  // < (2/7) tan 20 deg = 0.104
  double slip;
  const double a = InclineAcceleration(mu, &slip);
  const double th = 20.0 * kPi / 180.0;
  const double expected = 9.81 * (std::sin(th) - mu * std::cos(th));
  std::printf("incline mu=0.05: a = %.6f m/s^2 (g(sin - mu cos) = %.6f), omega r / v = %.4f\n", a,
              expected, slip);
  EXPECT_NEAR(a, expected, 0.01 * expected);
  EXPECT_LT(slip, 0.9);
}

}  // namespace
}  // namespace dem
