// Mean-field accumulator on synthetic snapshots with known answers (its frames: observables_test).
#include <cmath>
#include <cstdint>
#include <limits>

#include <gtest/gtest.h>

#include "core/analysis/mean_field_accumulator.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

TEST(MeanFieldTest, MassWeightedVelocityCompacityAndValidity) {
  const double R = 0.05, h = 0.01;
  MeanFieldAccumulator acc(R, h);
  EXPECT_EQ(acc.n() % 2, 1);
  Particles p;
  // Two particles in the central cell (centred at the origin), masses 1:8.
  p.Add(Vec3(0.001, 0, 0), Vec3(1, 0, 0), Vec3::Zero(), 0.002, 1000.0);
  p.Add(Vec3(-0.001, 0.002, 0), Vec3(0, 1, 0), Vec3::Zero(), 0.004, 1000.0);
  acc.Accumulate(p);
  p.v[0] = Vec3(3, 0, 0);
  acc.Accumulate(p);
  const MeanFields f = acc.Result(0.0, 1.0);
  const int c = acc.n() / 2;
  const size_t k = (static_cast<size_t>(c) * f.ny + c) * f.nx + c;
  // sum m v / sum m over both snapshots: x: (1 + 3) m1 / (2 (m1 + m2)), y: 2 m2 / (2 (m1 + m2)).
  const double m1 = p.mass[0], m2 = p.mass[1];
  EXPECT_NEAR(f.velocity[3 * k + 0], 4.0 * m1 / (2.0 * (m1 + m2)), 1e-12);
  EXPECT_NEAR(f.velocity[3 * k + 1], 2.0 * m2 / (2.0 * (m1 + m2)), 1e-12);
  const double vol = kPi / 6.0 * (std::pow(0.002, 3) + std::pow(0.004, 3));
  EXPECT_NEAR(f.compacity[k], vol / (h * h * h), 1e-12);
  EXPECT_EQ(f.samples[k], 4);
  EXPECT_EQ(f.valid[k], 1);
  EXPECT_EQ(f.valid[0], 0);  // a corner cell of the cube
  EXPECT_NEAR(f.origin[0], -c * h, 1e-15);
}

TEST(MeanFieldTest, AFrameOfAFineGridIsMergedToAtMost128CellsPerAxis) {
  // 0.1 m / 0.7 mm: about 143 cells per axis, merged 2 x 2 into 72.
  const double R = 0.05, h = 0.0007;
  MeanFieldAccumulator acc(R, h);
  ASSERT_GT(acc.n(), MeanFieldAccumulator::kMaxSliceCells);
  Particles p;
  p.Add(Vec3(0, 0.01, -0.02), Vec3(0, 2, -1), Vec3::Zero(), 0.0002, 1000.0);
  acc.Accumulate(p);
  const FieldFrame f = acc.Frame(0.0, 1.0);
  const int m =
      (acc.n() + MeanFieldAccumulator::kMaxSliceCells - 1) / MeanFieldAccumulator::kMaxSliceCells;
  EXPECT_EQ(m, 2);
  EXPECT_LE(f.slice_ny, MeanFieldAccumulator::kMaxSliceCells);
  EXPECT_EQ(f.slice_ny, (acc.n() + m - 1) / m);
  EXPECT_DOUBLE_EQ(f.slice_cell, m * h);
  EXPECT_EQ(f.slice_compacity.size(), static_cast<size_t>(f.slice_ny) * f.slice_nz);
  // Momentum and volume are conserved by the merge: one particle's velocity, its volume spread
  // over the merged cell's m^2 fine cells.
  double volume = 0.0;
  int hit = -1;
  for (size_t s = 0; s < f.slice_compacity.size(); ++s) {
    volume += f.slice_compacity[s];
    if (f.slice_compacity[s] > 0) hit = static_cast<int>(s);
  }
  ASSERT_GE(hit, 0);
  EXPECT_NEAR(f.slice_vy[hit], 2.0, 1e-6);
  EXPECT_NEAR(f.slice_vz[hit], -1.0, 1e-6);
  EXPECT_NEAR(volume * m * m * h * h * h, kPi / 6.0 * std::pow(0.0002, 3), 1e-15);
}

// A blown-up particle (NaN, infinite or huge position) between two guard checks is skipped, not
// cast to a cell (UBSan checks the cast in the sanitizer build); the others still count.
TEST(MeanFieldTest, NonFiniteAndFarPositionsAreSkipped) {
  MeanFieldAccumulator acc(0.05, 0.01);
  const double inf = std::numeric_limits<double>::infinity();
  Particles p;
  p.Add(Vec3(0.001, 0, 0), Vec3(1, 0, 0), Vec3::Zero(), 0.002, 1000.0);
  for (const Vec3& x : {Vec3(std::nan(""), 0, 0), Vec3(0, inf, 0), Vec3(0, 0, -inf),
                        Vec3(1e30, 0, 0), Vec3(-1e30, -1e30, -1e30), Vec3(3e9, 0, 0)})
    p.Add(x, Vec3(1, 0, 0), Vec3::Zero(), 0.002, 1000.0);
  acc.Accumulate(p);
  const MeanFields f = acc.Result(0.0, 1.0);
  int64_t samples = 0;
  for (int64_t s : f.samples) samples += s;
  EXPECT_EQ(samples, 1);
}

}  // namespace
}  // namespace dem
