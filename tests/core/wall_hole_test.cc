// The rough wall must hold (SPEC "Walls"): its monolayer has vacancies, the widest one is measured
// (core/scene/wall_holes.h), and a bed particle pushed through it is held by the backing shell
// that BuildScene puts behind the wall spheres.
#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "core/engine/rough_wall.h"
#include "core/engine/world.h"
#include "core/scene/rough_wall_generator.h"
#include "core/scene/scene_builder.h"
#include "core/scene/wall_holes.h"

namespace dem {
namespace {

constexpr double kR = 0.015;   // tumbler radius, m
constexpr double kDw = 0.002;  // wall sphere diameter, m

std::shared_ptr<RoughWall> MakeWall(std::vector<Vec3> centres, double d) {
  return std::make_shared<RoughWall>(std::move(centres), kDw, 0.5 * d + 0.5 * kDw + 0.4 * d);
}

std::vector<Vec3> Centres() { return GenerateRoughWallCentres(kR + 0.5 * kDw, kDw, 7); }

// The widest hole by brute force: the farthest point from every centre over a lattice of the
// mid-surface `spacing` apart (a lower bound, within about `spacing` of the truth).
double DenseLargestHole(const std::vector<Vec3>& centres, double spacing) {
  const double rc = kR + 0.5 * kDw;
  const int64_t points = std::llround(4.0 * M_PI * rc * rc / (spacing * spacing));
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  double best = 0.0;
  for (int64_t s = 0; s < points; ++s) {
    const double z = 1.0 - (2.0 * s + 1.0) / points;
    const double rho = std::sqrt(1.0 - z * z);
    const Vec3 p = rc * Vec3(rho * std::cos(golden * s), rho * std::sin(golden * s), z);
    double nearest2 = 1e300;
    for (const Vec3& c : centres) nearest2 = std::min(nearest2, (c - p).squaredNorm());
    best = std::max(best, std::sqrt(nearest2));
  }
  return 2.0 * (best - 0.5 * kDw);
}

TEST(WallHole, LargestHoleAgreesWithABruteForceSearchAndIsEmpty) {
  const std::vector<Vec3> centres = Centres();
  const auto wall = MakeWall(centres, kDw);
  const WallHole hole = LargestWallHole(*wall, kR + 0.5 * kDw);
  const double spacing = kDw / 25.0;
  const double dense = DenseLargestHole(centres, spacing);
  // The generated layer has vacancies: some hole passes a sphere of a good fraction of d_w.
  EXPECT_GT(hole.passing_diameter, 0.3 * kDw);
  EXPECT_GE(hole.passing_diameter, dense - 1e-12);
  EXPECT_LE(hole.passing_diameter, dense + 2.0 * spacing);
  // Its centre is on the mid-surface, and no wall sphere comes nearer than the hole's radius.
  EXPECT_NEAR(hole.centre.norm(), kR + 0.5 * kDw, 1e-12);
  double nearest = 1e300;
  for (const Vec3& c : centres) nearest = std::min(nearest, (c - hole.centre).norm());
  EXPECT_NEAR(nearest, 0.5 * hole.passing_diameter + 0.5 * kDw, 1e-9);
}

TEST(WallHole, AHoleWiderThanTheTriangleSearchIsFoundByTheLattice) {
  // Clear a cap of radius 4 d_w around +z: its nearest centres are beyond kHoleSearchSpan / 2.
  std::vector<Vec3> centres;
  const Vec3 pole(0.0, 0.0, kR + 0.5 * kDw);
  for (const Vec3& c : Centres())
    if ((c - pole).norm() > 4.0 * kDw) centres.push_back(c);
  const WallHole hole = LargestWallHole(*MakeWall(centres, kDw), kR + 0.5 * kDw);
  // At least the cleared cap (within the lattice's spacing d_w), and no more than it plus the
  // widest vacancy next to it.
  EXPECT_GT(hole.passing_diameter, 2.0 * (4.0 * kDw - kDw - 0.5 * kDw));
  EXPECT_LT(hole.passing_diameter, 2.0 * (5.0 * kDw - 0.5 * kDw));
  EXPECT_LT((hole.centre - pole).norm(), 1.5 * kDw);
}

struct Pushed {
  double final_radius;  // |x| of the particle's centre at the end, m
  double speed;         // m/s
};

// One particle of diameter d started just inside the wall's inner surface in front of the widest
// hole, pushed outward through it by a load of 20 g, for 0.15 s (the wall still): time for its
// bounces on whatever holds it to die out.
Pushed PushThroughTheHole(double d, bool with_shell) {
  const auto wall = MakeWall(Centres(), d);
  const WallHole hole = LargestWallHole(*wall, kR + 0.5 * kDw);
  const Vec3 out = hole.centre.normalized();
  WorldConfig wc;
  wc.dt = wc.species.collision_time / 50.0;
  wc.gravity = 20.0 * 9.81 * out;
  World world(wc);
  world.AddParticle((kR - 0.5 * d - 1e-4) * out, Vec3::Zero(), d);
  if (with_shell) {
    EXPECT_DOUBLE_EQ(SetRoughWallAndShell(world, wall, kR), kR + kDw);
  } else {
    world.SetRoughWall(wall, kR);
  }
  world.Run(std::llround(0.15 / wc.dt));
  return {world.particles().x[0].norm(), world.particles().v[0].norm()};
}

double HoleDiameter() {
  return LargestWallHole(*MakeWall(Centres(), kDw), kR + 0.5 * kDw).passing_diameter;
}

TEST(WallHole, AParticleThroughTheWidestHoleIsHeldByTheBackingShell) {
  const double d = 0.8 * HoleDiameter();
  const Pushed p = PushThroughTheHole(d, true);
  // Through the layer (beyond its mid-surface), resting on the shell at R + d_w with the overlap
  // of a 20 g load (k_n delta = 20 m g: well under 1% of d).
  EXPECT_GT(p.final_radius, kR + 0.5 * kDw);
  EXPECT_LT(p.final_radius, kR + kDw - 0.5 * d + 0.01 * d);
  EXPECT_GT(p.final_radius, kR + kDw - 0.5 * d - 0.01 * d);
  EXPECT_LT(p.speed, 0.01);
  // Without the shell the same particle leaves the tumbler: the shell is what holds it.
  const Pushed lost = PushThroughTheHole(d, false);
  EXPECT_GT(lost.final_radius, kR + 2.0 * kDw);
}

TEST(WallHole, AParticleWiderThanEveryHoleIsHeldByTheWallSpheres) {
  const double d = 1.3 * HoleDiameter();
  const Pushed p = PushThroughTheHole(d, true);
  EXPECT_LT(p.final_radius, kR + 0.5 * kDw);
  EXPECT_LT(p.speed, 0.01);
}

TEST(WallHole, BuildSceneBacksARoughWallWithItsShell) {
  SimConfig config;
  config.tumbler_radius = kR;
  config.d = 0.003;
  config.roughness = kDw;
  config.fill = 0.1;
  StatusOr<Scene> scene = BuildScene(config, 1);
  ASSERT_TRUE(scene.ok()) << scene.status().message();
  EXPECT_DOUBLE_EQ(scene->backing_shell_radius, kR + kDw);
  EXPECT_DOUBLE_EQ(scene->world->smooth_wall_radius(), kR + kDw);
  EXPECT_GT(scene->wall_hole.passing_diameter, 0.0);
  config.roughness = 0.0;
  StatusOr<Scene> smooth = BuildScene(config, 1);
  ASSERT_TRUE(smooth.ok());
  EXPECT_DOUBLE_EQ(smooth->world->smooth_wall_radius(), kR);
  EXPECT_EQ(smooth->world->rough_wall(), nullptr);
}

}  // namespace
}  // namespace dem
