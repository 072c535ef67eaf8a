// Band deformation (core/analysis/band_tracker.h): the compacity of a lattice band of known solid
// fraction, zero outside the band; a prescribed axial displacement (uniform, then sheared with
// depth) moves the band's centroid by that displacement, with the particle arrays permuted in
// between; the choice of the snapshot after n circulations, its fallbacks, the horizon and the
// memory bound.
#include "core/analysis/band_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/scene/sim_config.h"

namespace dem {
namespace {

constexpr double kR = 0.07;
constexpr double kCell = 0.004;  // grid of 35 x 35 cells, boundaries at -0.07 + k 0.004
constexpr int kHalf = 17;
constexpr double kPitch = 0.001;  // touching spheres of diameter kPitch: compacity pi / 6

// A simple cubic lattice of touching spheres over x in [-0.05, -0.02], z in [-0.042, -0.010]
// (aligned with cell boundaries), y in [-0.01, 0.01].
Particles Lattice() {
  Particles p;
  for (int i = 0; i < 30; ++i)
    for (int j = -10; j < 10; ++j)
      for (int k = 0; k < 32; ++k)
        p.Add(Vec3(-0.05 + (i + 0.5) * kPitch, (j + 0.5) * kPitch, -0.042 + (k + 0.5) * kPitch),
              Vec3::Zero(), Vec3::Zero(), kPitch, 1000.0);
  return p;
}

BandOptions Options() {
  BandOptions o;
  o.x_min = -0.042;  // three whole cells: columns -0.0415 ... -0.0305
  o.x_max = -0.030;
  o.slab_half_width = 0.003;
  o.circulations = 2;
  return o;
}

int Cell(double x) { return static_cast<int>(std::floor(x / kCell + 0.5)) + kHalf; }
double CellCentre(int i) { return (i - kHalf) * kCell; }

// Compacity-weighted mean x of the cells of row iz (all rows when iz < 0).
double CentroidX(const BandDeformation& b, const std::vector<float>& c, int iz = -1) {
  double sum = 0.0, weight = 0.0;
  for (int z = 0; z < b.nz; ++z) {
    if (iz >= 0 && z != iz) continue;
    for (int x = 0; x < b.nx; ++x) {
      const double v = c[static_cast<size_t>(z) * b.nx + x];
      sum += v * (b.origin[0] + x * b.spacing);
      weight += v;
    }
  }
  return weight > 0.0 ? sum / weight : 0.0 / 0.0;
}

TEST(BandTrackerTest, LatticeBandHasItsSolidFractionAndNothingOutside) {
  // A slab half width of 3.2 pitches holds 6 or 7 lattice planes depending on where the lattice
  // sits in y: moved at random between samples, the whole-particle count is right on average.
  BandOptions o = Options();
  o.slab_half_width = 0.0032;
  BandTracker band(kR, kCell, o);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> offset(0.0, kPitch);
  const Particles base = Lattice();
  Particles p = base;
  for (int s = 0; s < 400; ++s) {
    const double u = offset(rng);
    for (size_t k = 0; k < p.size(); ++k) p.x[k].y() = base.x[k].y() + u;
    band.Observe(p, 1.0 + 2e-4 * s);
  }
  EXPECT_EQ(band.tagged_particles(), 12 * 20 * 32);
  const BandDeformation b = band.Result(0.0 / 0.0);
  ASSERT_EQ(b.nx, 2 * kHalf + 1);
  ASSERT_EQ(b.nz, 2 * kHalf + 1);
  EXPECT_DOUBLE_EQ(b.origin[0], -kHalf * kCell);
  EXPECT_DOUBLE_EQ(b.origin[1], -kHalf * kCell);
  EXPECT_EQ(b.snapshots, 1);  // 0.08 s: one (unfinished) interval
  ASSERT_EQ(b.initial_compacity.size(), static_cast<size_t>(b.nx * b.nz));
  const double solid = kPi / 6.0;
  int band_cells = 0;
  for (int iz = 0; iz < b.nz; ++iz)
    for (int ix = 0; ix < b.nx; ++ix) {
      const double c = b.initial_compacity[static_cast<size_t>(iz) * b.nx + ix];
      const bool in_band =
          ix >= Cell(-0.040) && ix <= Cell(-0.032) && iz >= Cell(-0.040) && iz <= Cell(-0.012);
      if (in_band) {
        ++band_cells;
        EXPECT_NEAR(c, solid, 0.02 * solid) << "cell " << ix << ", " << iz;
      } else {
        // Untagged lattice particles fill x in [-0.05, -0.042) and (-0.030, -0.02]: not counted.
        EXPECT_EQ(c, 0.0) << "cell " << ix << ", " << iz;
      }
    }
  EXPECT_EQ(band_cells, 3 * 8);
  EXPECT_NEAR(CentroidX(b, b.initial_compacity), -0.036, 1e-9);
}

TEST(BandTrackerTest, AxialDisplacementMovesTheCentroidEvenWhenArraysArePermuted) {
  const double dx = 0.0053;  // more than a cell: a band found by position would not move
  BandTracker band(kR, kCell, Options());
  Particles p = Lattice();
  for (int s = 0; s < 50; ++s) band.Observe(p, 1.0 + 0.002 * s);
  // Shuffle the arrays (as neighbour-list rebuilds do), then shift every particle along x, so that
  // untagged particles now sit where the band was.
  std::vector<uint32_t> order(p.size());
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937(3));
  p.Permute(order);
  for (Vec3& x : p.x) x.x() += dx;
  for (int s = 0; s < 50; ++s) band.Observe(p, 2.0 + 0.002 * s);
  const BandDeformation b = band.Result(0.5);  // 2 T = 1 s after the tagging: the second interval
  EXPECT_DOUBLE_EQ(b.circulations, 2.0);
  EXPECT_NEAR(b.time_s, 2.049, 1e-9);
  EXPECT_NEAR(b.initial_time_s, 1.049, 1e-9);
  const double before = CentroidX(b, b.initial_compacity);
  const double after = CentroidX(b, b.compacity);
  EXPECT_NEAR(before, -0.036, 0.5 * kCell);
  EXPECT_NEAR(after - before, dx, 0.5 * kCell);
  // The tagged volume in the slab is conserved.
  const double total0 =
      std::accumulate(b.initial_compacity.begin(), b.initial_compacity.end(), 0.0);
  const double total1 = std::accumulate(b.compacity.begin(), b.compacity.end(), 0.0);
  EXPECT_NEAR(total1, total0, 1e-5 * total0);
}

TEST(BandTrackerTest, ShearedBandMovesEachRowByItsOwnDisplacement) {
  // The paper's deformation: poleward near the surface, towards the equator deeper down.
  auto shift = [](double z) { return 0.006 * (z + 0.026) / 0.016; };  // -6 mm ... +6 mm
  BandTracker band(kR, kCell, Options());
  Particles p = Lattice();
  for (int s = 0; s < 20; ++s) band.Observe(p, 0.01 * s);
  for (Vec3& x : p.x) x.x() += shift(x.z());
  for (int s = 0; s < 20; ++s) band.Observe(p, 1.5 + 0.01 * s);
  const BandDeformation b = band.Result(1.6);  // one circulation fits (1.69 s), not two
  EXPECT_DOUBLE_EQ(b.circulations, 1.0);
  int rows = 0;
  for (int iz = Cell(-0.040); iz <= Cell(-0.012); ++iz) {
    // Mean displacement of the row's lattice layers (z uniform in the cell).
    const double expected = shift(CellCentre(iz));
    EXPECT_NEAR(CentroidX(b, b.compacity, iz) - CentroidX(b, b.initial_compacity, iz), expected,
                0.5 * kCell)
        << "row z = " << CellCentre(iz);
    ++rows;
  }
  EXPECT_EQ(rows, 8);
}

TEST(BandTrackerTest, ChoosesTheSnapshotNearestWholeCirculations) {
  std::vector<double> times;
  for (int k = 0; k < 30; ++k) times.push_back(1.05 + 0.1 * k);  // a window from 1.0 to 4.0 s
  const double tag = 1.0, last = 3.999;
  BandChoice c = ChooseBandSnapshot(times, tag, last, 0.73, 2);  // target 2.46 s
  EXPECT_EQ(c.index, 14u);                                       // 2.45 s
  EXPECT_DOUBLE_EQ(c.circulations, 2.0);
  c = ChooseBandSnapshot(times, tag, last, 0.73, 5);  // 3.65 s do not fit in 3 s: four, at 3.92 s
  EXPECT_EQ(c.index, 29u);
  EXPECT_DOUBLE_EQ(c.circulations, 4.0);
  c = ChooseBandSnapshot(times, tag, last, 0.99, 3);  // three, at 3.97 s: the last
  EXPECT_EQ(c.index, 29u);
  EXPECT_DOUBLE_EQ(c.circulations, 3.0);
  c = ChooseBandSnapshot(times, tag, last, 1.42, 2);  // two, at 3.84 s
  EXPECT_EQ(c.index, 28u);
  EXPECT_DOUBLE_EQ(c.circulations, 2.0);
  c = ChooseBandSnapshot(times, tag, last, 3.5, 2);  // not even one: the last, fractional
  EXPECT_EQ(c.index, 29u);
  EXPECT_NEAR(c.circulations, (3.95 - 1.0) / 3.5, 1e-12);
  c = ChooseBandSnapshot(times, tag, last, 0.0 / 0.0, 2);  // no recirculation time
  EXPECT_EQ(c.index, 29u);
  EXPECT_TRUE(std::isnan(c.circulations));
}

// A time that no run gives (a damaged checkpoint's) falls back to the last snapshot, fractional,
// where the count used to reach an integer cast as -inf or NaN (undefined; UBSan flags it).
TEST(BandTrackerTest, ATimeFarOffCountsNoWholeCirculation) {
  const std::vector<double> times = {1.05, 1.15};
  for (double last : {-1e300, std::nan("")}) {
    const BandChoice c = ChooseBandSnapshot(times, 1.0, last, 1e-300, 2);
    EXPECT_EQ(c.index, 1u) << last;
    EXPECT_NEAR(c.circulations, 0.15 / 1e-300, 1e288) << last;
  }
}

TEST(BandTrackerTest, ResultUsesTheNearestSnapshotAndFallsBackWhenTheWindowIsShort) {
  BandTracker band(kR, kCell, Options());
  const Particles p = Lattice();
  for (int s = 0; s < 300; ++s) band.Observe(p, 1.0 + 0.01 * s);  // up to 3.99 s
  EXPECT_DOUBLE_EQ(band.interval_s(), 0.1);
  const std::vector<double> times = band.SnapshotTimes();
  ASSERT_EQ(times.size(), 30u);
  const double target = 1.0 + 2 * 0.73;
  const BandDeformation b = band.Result(0.73);
  EXPECT_EQ(b.snapshots, 30);
  EXPECT_DOUBLE_EQ(b.circulations, 2.0);
  EXPECT_DOUBLE_EQ(b.circulation_time_s, 0.73);
  EXPECT_DOUBLE_EQ(b.tag_time_s, 1.0);
  for (double t : times) EXPECT_LE(std::abs(b.time_s - target), std::abs(t - target) + 1e-12);
  EXPECT_LE(std::abs(b.time_s - target), 0.05 + 1e-9);
  EXPECT_NEAR(b.initial_time_s, times.front(), 1e-12);

  const BandDeformation short_window = band.Result(3.5);
  EXPECT_DOUBLE_EQ(short_window.time_s, times.back());
  EXPECT_NEAR(short_window.circulations, (times.back() - 1.0) / 3.5, 1e-12);
  EXPECT_LT(short_window.circulations, 1.0);
  EXPECT_GT(short_window.circulations, 0.8);
}

TEST(BandTrackerTest, HorizonAndMemoryBoundLimitTheSnapshots) {
  BandOptions o = Options();
  o.horizon_s = 1.0;
  BandTracker limited(kR, kCell, o);
  const Particles p = Lattice();
  for (int s = 0; s < 300; ++s) limited.Observe(p, 0.01 * s);
  const BandDeformation b = limited.Result(2.0);
  EXPECT_LE(b.snapshots, 11);  // 0 ... 1 s
  EXPECT_GE(b.snapshots, 10);
  EXPECT_LE(b.time_s, 1.0);
  EXPECT_NEAR(b.circulations, b.time_s / 2.0, 1e-12);  // T beyond the horizon: fractional

  o.max_values = 35 * 35 * 5;  // five snapshots over the 1 s horizon
  BandTracker coarse(kR, kCell, o);
  EXPECT_DOUBLE_EQ(coarse.interval_s(), 0.2);
}

TEST(BandTrackerTest, NoSampleGivesNoSnapshot) {
  BandTracker band(kR, kCell, Options());
  const BandDeformation b = band.Result(1.0);
  EXPECT_EQ(b.snapshots, 0);
  EXPECT_TRUE(b.compacity.empty());
  EXPECT_EQ(b.tagged_particles, 0);
}

// A blown-up particle (NaN, infinite or huge position) of the band is skipped, not cast to a cell
// (UBSan checks the cast in the sanitizer build).
TEST(BandTrackerTest, NonFiniteAndFarPositionsAreSkipped) {
  BandOptions o;
  o.x_min = -0.05;
  o.x_max = -0.02;
  o.slab_half_width = 0.01;
  BandTracker band(kR, kCell, o);
  Particles p = Lattice();
  band.Observe(p, 0.0);
  const double inf = std::numeric_limits<double>::infinity();
  const Vec3 far[] = {Vec3(std::nan(""), 0, 0), Vec3(inf, 0, 0),   Vec3(0, 0, -inf),
                      Vec3(1e30, 0, 1e30),      Vec3(-1e30, 0, 0), Vec3(-0.03, 0, 3e9)};
  for (size_t k = 0; k < 6; ++k) p.x[k] = far[k];
  band.Observe(p, 0.05);
  EXPECT_GT(band.tagged_particles(), 0);
}

}  // namespace
}  // namespace dem
