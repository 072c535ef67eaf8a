// The skin that follows the step (core/engine/skin_policy.h): the choice widens with the
// displacement per step and stays within its bounds; a World measures that displacement at each
// build and takes the chosen skin; and its lists stay exact while the skin changes.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <random>
#include <set>
#include <utility>

#include <gtest/gtest.h>

#include "core/engine/rough_wall.h"
#include "core/engine/skin_policy.h"
#include "core/engine/world.h"
#include "core/scene/bed_placement.h"
#include "core/scene/rough_wall_generator.h"
#include "tests/core/brute_force.h"

namespace dem {
namespace {

constexpr double kD = 0.002;

TEST(SkinPolicyTest, ChoiceWidensWithTheStepAndKeepsItsBounds) {
  double previous = 0.0;
  for (double mu = 1e-6; mu < 1.0; mu *= 1.25) {
    const double sigma = SkinPolicy::Choose(mu * kD, kD) / kD;
    EXPECT_GE(sigma, SkinPolicy::kMinFraction - 1e-12) << "mu " << mu;
    EXPECT_LE(sigma, SkinPolicy::kMaxFraction + 1e-12) << "mu " << mu;
    EXPECT_GE(sigma, previous - 1e-12) << "mu " << mu;
    // The choice is the grid's cheapest: no neighbouring fraction costs less.
    for (double other : {sigma - SkinPolicy::kGridStep, sigma + SkinPolicy::kGridStep}) {
      if (other < SkinPolicy::kMinFraction - 1e-9 || other > SkinPolicy::kMaxFraction + 1e-9)
        continue;
      EXPECT_LE(SkinPolicy::Cost(sigma, mu), SkinPolicy::Cost(other, mu)) << "mu " << mu;
    }
    previous = sigma;
  }
  // At rest the list costs nothing to keep: the narrowest skin. A particle crossing a tenth of a
  // diameter per step would rebuild every few steps: the widest.
  EXPECT_DOUBLE_EQ(SkinPolicy::Choose(0.0, kD), SkinPolicy::kMinFraction * kD);
  EXPECT_DOUBLE_EQ(SkinPolicy::Choose(0.1 * kD, kD), SkinPolicy::kMaxFraction * kD);
  // The presets of bench-4mm (fastest particle ~0.5 m/s): the reference step (dt = 2e-6 s) keeps
  // a skin narrower than the fast preset's (dt = 5e-5 s).
  EXPECT_LT(SkinPolicy::Choose(0.5 * 2e-6, 0.0042), SkinPolicy::Choose(0.5 * 5e-5, 0.0042));
}

// Particles on a loose lattice, far apart, all drifting at one velocity without gravity: the
// largest displacement per step is exactly |v| dt, so each measured build must take
// Choose(|v| dt).
TEST(SkinPolicyTest, WorldTakesTheSkinOfItsMeasuredStep) {
  WorldConfig c;
  c.gravity = Vec3::Zero();
  c.dt = 1e-5;
  c.skin = 0.2 * kD;
  c.adaptive_skin = true;
  World w(c);
  for (int k = 0; k < 64; ++k)
    w.AddParticle(Vec3(0.006 * (k % 4), 0.006 * (k / 4 % 4), 0.006 * (k / 16)), Vec3::Zero(), kD);
  const auto drift = [&](double speed) {
    Particles& p = w.mutable_particles();
    for (size_t i = 0; i < p.size(); ++i)
      p.v[i] = Vec3(speed, 0.6 * speed, 0.0) / std::hypot(1.0, 0.6);
  };
  for (double speed : {0.3, 3.0, 0.05}) {
    const double u = speed * c.dt;
    // Away from a switch of the grid, so that round-off cannot decide the expected value.
    ASSERT_EQ(SkinPolicy::Choose(0.98 * u, kD), SkinPolicy::Choose(1.02 * u, kD)) << speed;
    drift(speed);
    const int64_t builds = w.list_builds();
    while (w.list_builds() < builds + 3) w.Step();
    std::printf("speed %.2f m/s: skin %.3g d\n", speed, w.skin() / kD);
    EXPECT_DOUBLE_EQ(w.skin(), SkinPolicy::Choose(u, kD)) << "speed " << speed;
  }
  // The three speeds span the choices: narrowest for the slow drift, wider for the fast one.
  drift(0.05);
  EXPECT_LT(SkinPolicy::Choose(0.05 * c.dt, kD), SkinPolicy::Choose(3.0 * c.dt, kD));
}

// The coarse step of the tests below (tc/10 at a soft tc), with the adaptive skin.
WorldConfig CoarseAdaptive() {
  WorldConfig c;
  c.dt = 2e-5;
  c.species.collision_time = 2e-4;
  c.skin = 0.2 * kD;
  c.adaptive_skin = true;
  return c;
}

// `count` particles at random inside radius R - margin, velocities uniform in +-speed/2, diameters
// kD (1 +- spread).
void AddRandomParticles(World& w, double R, double margin, int count, double speed, double spread,
                        uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto u = [&] { return Uniform01(rng) - 0.5; };
  for (int added = 0; added < count;) {
    const Vec3 x = 2.0 * R * Vec3(u(), u(), u());
    if (x.norm() > R - margin) continue;
    w.AddParticle(x, speed * Vec3(u(), u(), u()), kD * (1.0 + 2.0 * spread * u()));
    ++added;
  }
}

// A rough wall of d_w spheres for a tumbler of radius R, its grid fitted to the widest skin.
std::shared_ptr<RoughWall> SmallRoughWall(double R, double dw) {
  return std::make_shared<RoughWall>(GenerateRoughWallCentres(R + 0.5 * dw, dw, 7), dw,
                                     SkinPolicy::WidestWallReach(kD, dw));
}

// A violent start in a turning sphere at a coarse step: the skin changes as the particles slow
// down, and every list between finds exactly the touching pairs.
TEST(SkinPolicyTest, ListsStayExactWhileTheSkinChanges) {
  WorldConfig c = CoarseAdaptive();
  c.species.restitution = 0.3;  // calms down within the run
  c.threads = 2;
  c.reorder_every = 3;
  World w(c);
  const double R = 0.03;
  w.SetSmoothWall(R);
  w.SetTumblerAngularVelocity(20.0);
  AddRandomParticles(w, R, 0.002, 1200, 2.0, 0.1, 17);
  std::set<double> skins;
  for (int s = 0; s < 3000; ++s) {
    w.Step();
    skins.insert(w.skin());
    if (s % 200 == 0) {
      const auto listed = w.TouchingPairs();
      const std::set<std::pair<uint32_t, uint32_t>> found(listed.begin(), listed.end());
      EXPECT_EQ(found, BruteForce(w.particles())) << "step " << s;
    }
  }
  std::printf("%ld list builds in 3000 steps, %zu skins from %.3g to %.3g d\n",
              static_cast<long>(w.list_builds()), skins.size(), *skins.begin() / kD,
              *skins.rbegin() / kD);
  EXPECT_GE(skins.size(), 3u);
}

// (bed particle, wall sphere) pairs that overlap, by a search of the whole wall.
std::set<std::pair<uint32_t, uint32_t>> WallBruteForce(const World& w, const RoughWall& wall) {
  std::set<std::pair<uint32_t, uint32_t>> truth;
  const Particles& p = w.particles();
  const double c = std::cos(-w.tumbler_angle()), s = std::sin(-w.tumbler_angle());
  for (uint32_t i = 0; i < p.size(); ++i) {
    const Vec3 xt(p.x[i][0], c * p.x[i][1] - s * p.x[i][2], s * p.x[i][1] + c * p.x[i][2]);
    const double reach = p.radius[i] + 0.5 * wall.diameter();
    for (uint32_t k = 0; k < wall.size(); ++k)
      if ((wall.centre(k) - xt).squaredNorm() < reach * reach) truth.emplace(i, k);
  }
  return truth;
}

// Checks the rough-wall contacts of the lists against WallBruteForce; returns how many there are.
size_t ExpectWallContactsExact(const World& w, const RoughWall& wall, int step) {
  const auto listed = w.TouchingRoughWallPairs();
  const std::set<std::pair<uint32_t, uint32_t>> found(listed.begin(), listed.end());
  const auto truth = WallBruteForce(w, wall);
  EXPECT_EQ(found, truth) << "step " << step;
  return truth.size();
}

// A bed tumbling fast in a rough sphere at a coarse step, the skin changing as it goes: the
// contacts with the wall spheres found through the candidate lists are exactly those of a search
// of the whole wall, at every check (the wall's test allows a candidate the whole skin in the
// tumbler frame, where the wall spheres do not move).
TEST(SkinPolicyTest, RoughWallContactsStayExactWhileTheSkinChanges) {
  const double R = 0.02, dw = 0.002;
  auto wall = SmallRoughWall(R, dw);
  WorldConfig c = CoarseAdaptive();
  c.threads = 2;
  World w(c);
  w.SetRoughWall(wall, R);
  w.SetSmoothWall(R + dw);
  w.SetTumblerAngularVelocity(30.0);
  AddRandomParticles(w, R, 0.0012, 1500, 1.0, 0.0, 23);
  std::set<double> skins;
  size_t touching = 0;
  for (int s = 0; s < 4000; ++s) {
    w.Step();
    skins.insert(w.skin());
    if (s % 50 != 0) continue;
    touching += ExpectWallContactsExact(w, *wall, s);
  }
  std::printf(
      "%ld list builds in 4000 steps, %zu skins from %.3g to %.3g d, %zu wall contacts "
      "checked\n",
      static_cast<long>(w.list_builds()), skins.size(), *skins.begin() / kD, *skins.rbegin() / kD,
      touching);
  EXPECT_GT(touching, 1000u);
  EXPECT_GE(skins.size(), 2u);
}

// A frictionless particle lying at the bottom of a rough sphere that turns under it: it stays
// about where it is in the lab while the wall spheres pass beneath, so that mostly the wall's own
// test (a candidate moved the skin in the tumbler frame) rebuilds its list; every wall sphere
// that sweeps into it must be found.
TEST(SkinPolicyTest, AWallTurningUnderRestingParticlesIsFoundInTime) {
  const double R = 0.02, dw = 0.0005;  // small bumps: the particle rides on them
  auto wall = SmallRoughWall(R, dw);
  WorldConfig c = CoarseAdaptive();
  c.species.friction = 0.0;
  c.species.wall_friction = 0.0;
  c.species.restitution = 0.1;  // stays down on the bumps
  World w(c);
  w.SetRoughWall(wall, R);
  w.SetSmoothWall(R + dw);
  w.SetTumblerAngularVelocity(2.0);
  w.AddParticle(Vec3(0.0, 0.0, -(R - 0.5 * kD)), Vec3::Zero(), kD);
  size_t touching = 0;
  for (int s = 0; s < 6000; ++s) {
    w.Step();
    if (s % 5 != 0) continue;
    touching += ExpectWallContactsExact(w, *wall, s);
  }
  std::printf("%ld list builds in 6000 steps, skin %.3g d, %zu wall contacts checked\n",
              static_cast<long>(w.list_builds()), w.skin() / kD, touching);
  EXPECT_GT(touching, 1000u);
  EXPECT_GT(w.list_builds(), 10);
}

}  // namespace
}  // namespace dem
