// The cell list + Verlet skin finds exactly the touching pairs of a brute-force search, on random
// configurations and across many rebuilds (with the arrays re-sorted by cell), and contact
// histories survive the rebuilds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/engine/neighbor_list.h"
#include "core/engine/world.h"
#include "core/run/stability_guard.h"
#include "core/scene/bed_placement.h"
#include "tests/core/brute_force.h"

namespace dem {
namespace {

TEST(NeighborListTest, BuildMatchesBruteForceOnRandomConfigurations) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    Particles p;
    const double box = 0.03;
    for (int k = 0; k < 1500; ++k) {
      p.Add(Vec3(box * Uniform01(rng), box * Uniform01(rng), box * Uniform01(rng)), Vec3::Zero(),
            Vec3::Zero(), 0.002 * (0.5 + Uniform01(rng)), 1000.0);
    }
    NeighborList list(0.0003, true);
    list.Build(p, {}, 1 + trial % 2);
    std::set<std::pair<uint32_t, uint32_t>> found;
    for (uint32_t i = 0; i < p.size(); ++i)
      for (uint32_t s = list.start_[i]; s < list.start_[i + 1]; ++s) {
        const uint32_t j = list.j_[s];
        ASSERT_GT(j, i);
        const double rs = p.radius[i] + p.radius[j];
        if ((p.x[i] - p.x[j]).squaredNorm() < rs * rs) found.emplace(i, j);
      }
    const auto truth = BruteForce(p);
    EXPECT_GT(truth.size(), 500u);
    EXPECT_EQ(found, truth) << "trial " << trial;
  }
}

// The list is every pair within r_i + r_j + skin, no more, in rows sorted by j. One large particle
// makes the cells several times wider than the rest, so that a row has far more candidates than
// the search's first buffer holds (256) and it has to grow.
TEST(NeighborListTest, ListsExactlyThePairsWithinTheSkinInSortedRows) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 4; ++trial) {
    Particles p;
    const double box = 0.02, skin = 0.0004;
    const int count = 3000;
    for (int k = 0; k < count; ++k) {
      const double r = k == 0 && trial >= 2 ? 0.006 : 0.0008 * (0.5 + Uniform01(rng));
      p.Add(Vec3(box * Uniform01(rng), box * Uniform01(rng), box * Uniform01(rng)), Vec3::Zero(),
            Vec3::Zero(), r, 1000.0);
    }
    NeighborList list(skin, false);
    list.Build(p, {}, 1 + trial % 2);
    std::set<std::pair<uint32_t, uint32_t>> listed;
    for (uint32_t i = 0; i < p.size(); ++i) {
      for (uint32_t s = list.start_[i]; s < list.start_[i + 1]; ++s) {
        if (s > list.start_[i]) {
          ASSERT_LT(list.j_[s - 1], list.j_[s]) << "row " << i;
        }
        listed.emplace(i, list.j_[s]);
      }
    }
    const auto truth = BruteForce(p, skin);
    EXPECT_GT(truth.size(), 3000u);
    EXPECT_EQ(listed, truth) << "trial " << trial;
  }
}

TEST(NeighborListTest, WorldContactsMatchBruteForceAcrossRebuilds) {
  WorldConfig c;
  c.gravity = Vec3(0, 0, -9.81);
  c.threads = 2;
  c.reorder_every = 3;
  c.skin = 0.0002;  // small: rebuilds every few steps
  World w(c);
  const double R = 0.03;
  w.SetSmoothWall(R);
  w.SetTumblerAngularVelocity(20.0);
  std::mt19937_64 rng(11);
  int added = 0;
  while (added < 1500) {
    const Vec3 x(R * (2 * Uniform01(rng) - 1), R * (2 * Uniform01(rng) - 1),
                 R * (2 * Uniform01(rng) - 1));
    if (x.norm() > R - 0.002) continue;
    // Random overlapping start, random velocities: a violent, contact-rich first few hundred steps.
    w.AddParticle(x, Vec3(Uniform01(rng) - 0.5, Uniform01(rng) - 0.5, Uniform01(rng) - 0.5),
                  0.002 * (0.9 + 0.2 * Uniform01(rng)));
    ++added;
  }
  int checks = 0;
  for (int s = 0; s < 600; ++s) {
    w.Step();
    if (s % 50 == 0) {
      const auto listed = w.TouchingPairs();
      const std::set<std::pair<uint32_t, uint32_t>> found(listed.begin(), listed.end());
      EXPECT_EQ(found.size(), listed.size());
      EXPECT_EQ(found, BruteForce(w.particles())) << "step " << s;
      ++checks;
    }
  }
  std::printf("%ld list builds in 600 steps\n", static_cast<long>(w.list_builds()));
  EXPECT_GT(w.list_builds(), 20);
  EXPECT_EQ(checks, 12);
}

// A settled frictional pile, continued twice from the same state: once with its lists as they are
// (a huge skin: no rebuild), once with a tiny skin and a re-sort of the arrays at every rebuild.
// The two agree to round-off; a history lost or mis-assigned at a rebuild would show as a
// difference of the order of the tangential displacements. (Round-off differences in a dense
// frictional pile grow by ~10x per 1,000 steps, so the comparison is kept to 2,000 steps.)
TEST(NeighborListTest, ContactHistorySurvivesRebuildsAndReordering) {
  WorldConfig c;
  c.threads = 1;
  c.skin = 0.004;               // more than anything moves in the compared 2,000 steps
  c.species.restitution = 0.3;  // settles fast
  c.reorder_every = 0;
  World a(c);
  const double R = 0.025;
  a.SetSmoothWall(R);
  std::mt19937_64 rng(5);
  for (int k = 0; k < 500; ++k) {
    const int ix = k % 10, iy = k / 10 % 10, iz = k / 100;
    const Vec3 x(-0.016 + 0.0035 * ix + 1e-4 * Uniform01(rng), -0.016 + 0.0035 * iy,
                 -0.022 + 0.0035 * iz);
    if (x.norm() > R - 0.0016) continue;
    a.AddParticle(x, Vec3::Zero(), 0.003 * (0.97 + 0.06 * Uniform01(rng)));
  }
  a.Run(60000);  // 0.12 s: fallen and piled up
  a.SetTumblerAngularVelocity(5.0);
  World b = a;
  b.SetNeighborParameters(1e-5, 1);
  const int64_t builds_before = b.list_builds();
  const int64_t builds_a = a.list_builds();
  a.Run(2000);
  b.Run(2000);
  size_t loaded = 0;
  for (const Vec3& z : a.neighbor_list().zeta_) loaded += z.squaredNorm() > 0.0 ? 1 : 0;
  std::vector<Vec3> xa(a.particles().size()), xb(b.particles().size());
  for (size_t k = 0; k < xa.size(); ++k) {
    xa[a.particles().id[k]] = a.particles().x[k];
    xb[b.particles().id[k]] = b.particles().x[k];
  }
  double worst = 0.0;
  for (size_t k = 0; k < xa.size(); ++k) worst = std::max(worst, (xa[k] - xb[k]).norm());
  std::printf(
      "%zu particles, %ld rebuilds, %zu loaded springs, largest position difference %.3e m\n",
      xa.size(), static_cast<long>(b.list_builds() - builds_before), loaded, worst);
  EXPECT_EQ(a.list_builds(), builds_a);
  EXPECT_GT(b.list_builds() - builds_before, 30);
  EXPECT_GT(loaded, 150u);  // enough springs for the comparison to mean something
  EXPECT_LT(worst, 1e-12);
}

// A NaN, infinite or huge position (a blown-up or escaped particle) is kept out of the grid before
// any float-to-int cast (UBSan checks the casts in the sanitizer build): the others' pairs are
// still exactly the brute-force ones, the strays have none and are counted, and a World holding one
// steps on until the stability guard stops the run naming it.
TEST(NeighborListTest, NonFiniteAndHugePositionsAreStraysWithoutPairs) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Vec3> strays = {Vec3(std::nan(""), 0, 0), Vec3(0, inf, 0),
                                    Vec3(-inf, -inf, -inf),   Vec3(1e30, 0, 0),
                                    Vec3(-1e30, 1e30, -1e30), Vec3(0, 0, 2e3)};
  std::mt19937_64 rng(4);
  Particles p;
  for (int k = 0; k < 600; ++k) {
    if (k % 100 == 50) p.Add(strays[k / 100], Vec3::Zero(), Vec3::Zero(), 0.002, 1000.0);
    p.Add(Vec3(0.02 * Uniform01(rng), 0.02 * Uniform01(rng), 0.02 * Uniform01(rng)), Vec3::Zero(),
          Vec3::Zero(), 0.002, 1000.0);
  }
  for (int threads : {1, 2}) {
    NeighborList list(0.0003, true);
    list.Build(p, {}, threads);
    EXPECT_EQ(list.grid().strays(), strays.size());
    std::set<std::pair<uint32_t, uint32_t>> found;
    for (uint32_t i = 0; i < p.size(); ++i) {
      if (list.grid().IsStray(i)) {
        EXPECT_EQ(list.start_[i + 1], list.start_[i]) << i;
      }
      for (uint32_t s = list.start_[i]; s < list.start_[i + 1]; ++s) {
        const uint32_t j = list.j_[s];
        EXPECT_FALSE(list.grid().IsStray(j)) << i << " " << j;
        const double rs = p.radius[i] + p.radius[j];
        if ((p.x[i] - p.x[j]).squaredNorm() < rs * rs) found.emplace(i, j);
      }
    }
    EXPECT_GT(found.size(), 50u);
    EXPECT_EQ(found, BruteForce(p)) << threads;
    // The grid spans the particles in range, not the strays: a few cells per axis.
    EXPECT_LE(list.grid().nx() * list.grid().ny() * list.grid().nz(), 10 * 10 * 10);
  }

  // No wall: nothing pushes a stray back into range, so it stays one.
  for (const Vec3& x : strays) {
    WorldConfig c;
    c.threads = 2;
    c.reorder_every = 1;
    World w(c);
    const double R = 0.02;
    for (int k = 0; k < 216; ++k)  // a lattice of 6^3 apart: only the stray breaks a guard
      w.AddParticle(0.0025 * Vec3(k % 6, k / 6 % 6, k / 36), Vec3::Zero(), 0.002);
    w.Run(10);
    w.mutable_particles().x[17] = x;
    const int64_t id = w.particles().id[17];
    w.Run(20);
    EXPECT_EQ(w.neighbor_list().grid().strays(), 1u);
    GuardLimits limits;
    limits.escape_radius = R + 0.004;
    const Status s = StabilityGuard(limits).Check(w.particles(), w.TakeMaxOverlapRatio(),
                                                  w.KineticEnergy(), w.step_count(), w.time());
    ASSERT_FALSE(s.ok()) << x.transpose();
    EXPECT_NE(s.message().find("particle " + std::to_string(id)), std::string::npos) << s.message();
  }
}

// Particles far from the bed but in range (an escape 900 m out on every axis, on both sides) would
// stretch the grid to 1024^3 cells, a 4 GiB allocation (found by checkpoint_fuzz): the grid stays
// under its cap, keeps fine cells around the bed, and the pairs are still exactly the brute-force
// ones.
TEST(NeighborListTest, FarParticlesDoNotStretchTheGrid) {
  std::mt19937_64 rng(8);
  Particles p;
  p.Add(Vec3(900, 900, 900), Vec3::Zero(), Vec3::Zero(), 0.002, 1000.0);
  for (int k = 0; k < 2000; ++k)
    p.Add(Vec3(0.03 * Uniform01(rng), 0.03 * Uniform01(rng), 0.03 * Uniform01(rng)), Vec3::Zero(),
          Vec3::Zero(), 0.002, 1000.0);
  p.Add(Vec3(-900, -900, -900), Vec3::Zero(), Vec3::Zero(), 0.002, 1000.0);
  p.Add(Vec3(-900, -900, -900.001), Vec3::Zero(), Vec3::Zero(), 0.002, 1000.0);  // a pair out there
  NeighborList list(0.0003, false);
  list.Build(p, {}, 2);
  const CellGrid& g = list.grid();
  const double cells = static_cast<double>(g.nx()) * g.ny() * g.nz();
  EXPECT_LE(cells, CellGrid::kMinCellCap);
  EXPECT_GE(std::min({g.nx(), g.ny(), g.nz()}), 64);  // the bed's 13 cells per axis and more
  std::set<std::pair<uint32_t, uint32_t>> found;
  for (uint32_t i = 0; i < p.size(); ++i)
    for (uint32_t s = list.start_[i]; s < list.start_[i + 1]; ++s) {
      const uint32_t j = list.j_[s];
      const double rs = p.radius[i] + p.radius[j];
      if ((p.x[i] - p.x[j]).squaredNorm() < rs * rs) found.emplace(i, j);
    }
  EXPECT_EQ(found, BruteForce(p));
  EXPECT_EQ(found.count({2001, 2002}), 1u);
}

}  // namespace
}  // namespace dem
