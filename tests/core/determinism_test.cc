// Same scene, seed and thread count: bit-identical particle arrays (static partitions, per-thread
// force buffers reduced in a fixed order, no atomics). And the particle count of the SPEC formula.
#include <cmath>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "core/engine/simd_level.h"
#include "core/engine/world.h"
#include "core/run/run_simulation.h"
#include "core/scene/bed_placement.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

std::vector<double> Flatten(const World& w) {
  const Particles& p = w.particles();
  std::vector<double> out(9 * p.size());
  for (size_t k = 0; k < p.size(); ++k) {
    const size_t i = static_cast<size_t>(p.id[k]);
    for (int a = 0; a < 3; ++a) {
      out[9 * i + a] = p.x[k][a];
      out[9 * i + 3 + a] = p.v[k][a];
      out[9 * i + 6 + a] = p.w[k][a];
    }
  }
  return out;
}

// `one_by_one`: Step() 300 times instead of Run(300), which drifts each next step inside the
// force loop of the step before (World::Run).
std::vector<double> RunPile(int threads, SimdLevel simd = SimdLevel::kAuto,
                            bool one_by_one = false) {
  WorldConfig c;
  c.threads = threads;
  c.simd = simd;
  World w(c);
  EXPECT_EQ(w.simd_level(), ResolveSimdLevel(simd));
  const double R = 0.03;
  w.SetSmoothWall(R);
  w.SetTumblerAngularVelocity(3.0);
  std::mt19937_64 rng(9);
  while (w.particles().size() < 3000) {
    const Vec3 x(R * (2 * Uniform01(rng) - 1), R * (2 * Uniform01(rng) - 1),
                 R * (2 * Uniform01(rng) - 1));
    if (x.norm() > R - 0.001) continue;
    w.AddParticle(x, Vec3(Uniform01(rng) - 0.5, 0.0, 0.0), 0.0015 * (0.95 + 0.1 * Uniform01(rng)));
  }
  if (one_by_one) {
    for (int s = 0; s < 300; ++s) w.Step();
  } else {
    w.Run(300);
  }
  EXPECT_GT(w.list_builds(), 3);  // the steps cross rebuilds (and re-sorts)
  return Flatten(w);
}

bool BitIdentical(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(DeterminismTest, SameThreadsGiveBitIdenticalArrays) {
  const auto one_a = RunPile(1), one_b = RunPile(1);
  const auto two_a = RunPile(2), two_b = RunPile(2);
  EXPECT_TRUE(BitIdentical(one_a, one_b));
  EXPECT_TRUE(BitIdentical(two_a, two_b));
  // Different thread counts sum forces in another order: equal to round-off only.
  double worst = 0.0;
  for (size_t k = 0; k < one_a.size(); k += 9)
    worst = std::max(worst, std::abs(one_a[k] - two_a[k]));
  EXPECT_LT(worst, 1e-9);
}

// Run(n) drifts each next step inside the step before, Step() in a pass of its own: the same
// arithmetic on each particle, so the same bits at every thread count.
TEST(DeterminismTest, RunGivesTheBitsOfSingleSteps) {
  for (int threads : {1, 2, 3}) {
    EXPECT_TRUE(BitIdentical(RunPile(threads, SimdLevel::kAuto, true),
                             RunPile(threads, SimdLevel::kAuto, false)))
        << threads << " threads";
  }
}

// The 4- and 8-lane laws (core/engine/simd_level.h) do the same arithmetic per contact, and the
// scatter does not depend on the width: one binary gives the same bits on v3 and v4 machines.
TEST(DeterminismTest, SimdLevelsGiveBitIdenticalArrays) {
  EXPECT_EQ(ResolveSimdLevel(SimdLevel::kAvx2), SimdLevel::kAvx2);
  EXPECT_EQ(ResolveSimdLevel(SimdLevel::kAvx512),
            Avx512Supported() ? SimdLevel::kAvx512 : SimdLevel::kAvx2);
  EXPECT_EQ(ResolveSimdLevel(SimdLevel::kAuto), DefaultSimdLevel());
  if (!Avx512Supported()) GTEST_SKIP() << "this CPU has no AVX-512: one level only";
  for (int threads : {1, 2}) {
    EXPECT_TRUE(
        BitIdentical(RunPile(threads, SimdLevel::kAvx2), RunPile(threads, SimdLevel::kAvx512)))
        << threads << " threads";
  }
}

TEST(DeterminismTest, RunSimulationIsReproducible) {
  SimConfig c;
  c.d = 0.008;
  c.fill = 0.1;
  c.settle_time = 0.02;
  c.warmup_revolutions = 0.0;
  c.sample_revolutions = 0.002;
  c.threads = 1;
  const StatusOr<RunOutput> a = RunSimulation(c, nullptr), b = RunSimulation(c, nullptr);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(BitIdentical(a->position, b->position));
  EXPECT_TRUE(BitIdentical(a->velocity, b->velocity));
  EXPECT_TRUE(BitIdentical(a->angular_velocity, b->angular_velocity));
  c.seed = 2;
  const StatusOr<RunOutput> other = RunSimulation(c, nullptr);
  ASSERT_TRUE(other.ok());
  EXPECT_FALSE(BitIdentical(a->position, other->position));
}

TEST(ParticleCountTest, FollowsTheFillFormula) {
  SimConfig c;  // bench-4mm: R = 7 cm, d = 4 mm, fill 0.3, phi 0.6, diameters in [0.95, 1.05] d
  // <d^3> of the uniform distribution is d^3 (1 + p^2).
  const double mean_v = kPi / 6.0 * std::pow(c.d, 3) * (1.0 + c.polydispersity * c.polydispersity);
  const double expected =
      c.fill * 4.0 / 3.0 * kPi * std::pow(c.tumbler_radius, 3) * c.packing / mean_v;
  EXPECT_EQ(BedParticleCount(c), std::llround(expected));
  EXPECT_EQ(BedParticleCount(c), 7698);
  c.polydispersity = 0.0;
  EXPECT_EQ(BedParticleCount(c), 7718);  // the LAMMPS peer's figure for monodisperse 4 mm
  c.polydispersity = 0.05;
  c.d = 0.002;
  EXPECT_NEAR(static_cast<double>(BedParticleCount(c)), 8.0 * 7698, 8.0);
}

}  // namespace
}  // namespace dem
