// The blocked, SIMD pair loop (core/engine/force_compute.h) against the plainest possible
// reference: every pair of a random dense packing tested directly and, if touching, given to the
// scalar contact law with its own history, forces and torques summed pair by pair. Over several
// calls (histories carried, contacts made and broken) and for 1, 2 and 3 threads, which exercises
// the per-thread buffers, the flags that replace the barrier and the rows finished early
// (NeighborList::reach_). Also the parallel build of the rough-wall candidates.
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "core/engine/contact_law.h"
#include "core/engine/force_compute.h"
#include "core/engine/neighbor_list.h"
#include "core/engine/rough_wall.h"
#include "core/engine/rough_wall_contacts.h"
#include "core/engine/simd.h"
#include "core/scene/bed_placement.h"
#include "core/scene/rough_wall_generator.h"

namespace dem {
namespace {

ContactParams TestParams() {
  ContactParams c;
  const double tc = 1e-4, e = 0.87;
  const double g = -std::log(e) / tc;
  c.kn_per_meff = (M_PI / tc) * (M_PI / tc) + g * g;
  c.damping_per_meff = 2.0 * g;
  c.mu = 0.5;
  return c;
}

// One pack of contacts evaluated in SIMD lanes gives, lane by lane, what the scalar law gives:
// sticking and sliding lanes, fresh and turned histories mixed in one pack.
TEST(PairForceTest, PackedLawMatchesScalarLawLaneByLane) {
  using simd::Pack;
  constexpr int L = simd::kLanes;
  const ContactParams c = TestParams();
  const double dt = 2e-6;
  std::mt19937_64 rng(11);
  int sliding = 0, sticking = 0;
  for (int trial = 0; trial < 200; ++trial) {
    double n[3][L], delta[L], m[L], v[3][L], z[3][L];
    for (int l = 0; l < L; ++l) {
      double a[3], norm = 0.0;
      for (double& x : a) {
        x = Uniform01(rng) - 0.5;
        norm += x * x;
      }
      for (int k = 0; k < 3; ++k) n[k][l] = a[k] / std::sqrt(norm);
      delta[l] = 1e-5 * Uniform01(rng);
      m[l] = 1e-4 * (0.5 + Uniform01(rng));
      for (int k = 0; k < 3; ++k) v[k][l] = 0.5 * (Uniform01(rng) - 0.5);
      const bool fresh = (trial + l) % 3 == 0;
      for (int k = 0; k < 3; ++k) z[k][l] = fresh ? 0.0 : 4e-5 * (Uniform01(rng) - 0.5);
    }
    Pack pn[3], pv[3], pz[3], pf[3], pft[3];
    for (int k = 0; k < 3; ++k) {
      pn[k] = simd::Load(n[k]);
      pv[k] = simd::Load(v[k]);
      pz[k] = simd::Load(z[k]);
    }
    ContactKernel<true>(c, pn, simd::Load(delta), simd::Load(m), pv, dt, pz, pf, pft);
    for (int l = 0; l < L; ++l) {
      const double sn[3] = {n[0][l], n[1][l], n[2][l]}, sv[3] = {v[0][l], v[1][l], v[2][l]};
      double sz[3] = {z[0][l], z[1][l], z[2][l]}, sf[3], sft[3];
      ContactKernel<true>(c, sn, delta[l], m[l], sv, dt, sz, sf, sft);
      const double fn = std::abs(sf[0] * sn[0] + sf[1] * sn[1] + sf[2] * sn[2]);
      const double ft = std::sqrt(sft[0] * sft[0] + sft[1] * sft[1] + sft[2] * sft[2]);
      (ft > 0.999 * c.mu * fn ? sliding : sticking) += 1;
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(pf[k][l], sf[k], 1e-12 * (std::abs(sf[k]) + 1e-9)) << trial << " " << l;
        EXPECT_NEAR(pft[k][l], sft[k], 1e-12 * (std::abs(sft[k]) + 1e-9)) << trial << " " << l;
        EXPECT_NEAR(pz[k][l], sz[k], 1e-12 * (std::abs(sz[k]) + 1e-15)) << trial << " " << l;
      }
    }
  }
  EXPECT_GT(sliding, 50);
  EXPECT_GT(sticking, 50);
}

struct Reference {
  std::vector<Vec3> f, torque;
};

// Direct evaluation: all pairs, the scalar law, history per pair (cleared when a pair separates,
// as the engine does).
Reference DirectForces(const Particles& p, const ContactParams& c, double dt,
                       std::map<std::pair<size_t, size_t>, std::array<double, 3>>* history) {
  Reference r{std::vector<Vec3>(p.size(), Vec3::Zero()), std::vector<Vec3>(p.size(), Vec3::Zero())};
  for (size_t i = 0; i < p.size(); ++i) {
    for (size_t j = i + 1; j < p.size(); ++j) {
      const Vec3 d = p.x[i] - p.x[j];
      const double rs = p.radius[i] + p.radius[j];
      if (d.squaredNorm() >= rs * rs) {
        history->erase({i, j});
        continue;
      }
      const double dist = d.norm();
      const Vec3 n = d / dist;
      const double m_eff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
      const Vec3 v = p.v[i] - p.v[j] - (p.radius[i] * p.w[i] + p.radius[j] * p.w[j]).cross(n);
      std::array<double, 3>& z = (*history)[{i, j}];
      double f[3], ft[3];
      ContactKernel<true>(c, n.data(), rs - dist, m_eff, v.data(), dt, z.data(), f, ft);
      const Vec3 fv(f[0], f[1], f[2]), q = -n.cross(Vec3(ft[0], ft[1], ft[2]));
      r.f[i] += fv;
      r.f[j] -= fv;
      r.torque[i] += p.radius[i] * q;
      r.torque[j] += p.radius[j] * q;
    }
  }
  return r;
}

// `count` spheres of diameter 1.2 to 1.8 mm at random in a 20 x 20 x 10 mm box (dense: most touch
// several others), with random velocities and spins.
Particles RandomDenseBox(uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  Particles p;
  const double box = 0.02;
  for (int k = 0; k < count; ++k) {
    p.Add(Vec3(box * Uniform01(rng), box * Uniform01(rng), 0.5 * box * Uniform01(rng)),
          Vec3(Uniform01(rng) - 0.5, Uniform01(rng) - 0.5, Uniform01(rng) - 0.5),
          Vec3(200.0 * (Uniform01(rng) - 0.5), 200.0 * (Uniform01(rng) - 0.5), 0.0),
          0.0015 * (0.8 + 0.4 * Uniform01(rng)), 2500.0);
  }
  return p;
}

TEST(PairForceTest, BlockedSimdLoopMatchesDirectSumForAnyThreadCount) {
  const ContactParams c = TestParams();
  const double dt = 2e-6;
  for (int threads : {1, 2, 3}) {
    Particles p = RandomDenseBox(5, 1200);
    NeighborList list(0.0006, true);
    list.Build(p, {}, threads);
    PairForceCompute pairs;
    ThreadTeam team(threads);
    const LinearSpringDashpot<true> eval{c, dt};
    std::map<std::pair<size_t, size_t>, std::array<double, 3>> history;
    size_t touching = 0;
    for (int call = 0; call < 4; ++call) {
      // Move everything a little between calls (within the skin): contacts are made and broken,
      // histories of lasting ones grow.
      for (size_t i = 0; i < p.size(); ++i) p.x[i] += 5e-5 * p.v[i];
      pairs.Compute(eval, list, p, team);
      const Reference r = DirectForces(p, c, dt, &history);
      touching = history.size();
      double scale = 0.0;
      for (const Vec3& f : r.f) scale = std::max(scale, f.norm());
      double tscale = 0.0;
      for (const Vec3& t : r.torque) tscale = std::max(tscale, t.norm());
      for (size_t i = 0; i < p.size(); ++i) {
        ASSERT_LT((p.f[i] - r.f[i]).norm(), 1e-11 * scale) << threads << " " << call << " " << i;
        ASSERT_LT((p.torque[i] - r.torque[i]).norm(), 1e-11 * tscale)
            << threads << " " << call << " " << i;
      }
    }
    EXPECT_GT(touching, 1000u) << "the packing should be dense";
  }
}

// rows_done is called once on every row, and only when the row's pair forces are complete (its own
// thread's pass, and the reactions of lower threads where they reach): what it sees is the final
// force, for any thread count.
TEST(PairForceTest, RowsDoneSeesEachRowOnceWithItsFinalForce) {
  const ContactParams c = TestParams();
  for (int threads : {1, 2, 3}) {
    Particles p = RandomDenseBox(8, 1500);
    CellGrid grid;  // sorted by cell, as World keeps them, so that most rows are reached by no
    grid.Bin(p.x, 0.0024);  // lower thread
    p.Permute(grid.order);
    NeighborList list(0.0006, true);
    list.Build(p, {}, threads);
    PairForceCompute pairs;
    ThreadTeam team(threads);
    const LinearSpringDashpot<true> eval{c, 2e-6};
    std::vector<int> calls_on(p.size(), 0);
    std::vector<Vec3> seen_f(p.size()), seen_t(p.size());
    std::mutex mu;
    int ranges = 0;
    pairs.Compute(eval, list, p, team, [&](size_t b, size_t e, int share, double*) {
      std::lock_guard<std::mutex> lock(mu);
      ++ranges;
      // The share's index is its rows' (the drift after the closing kick relies on it).
      size_t s0, s1;
      BalancedShare(list.work_, p.size(), share, threads, &s0, &s1);
      EXPECT_TRUE(s0 <= b && e <= s1) << threads << " " << share << " " << b << " " << e;
      for (size_t k = b; k < e; ++k) {
        ++calls_on[k];
        seen_f[k] = p.f[k];
        seen_t[k] = p.torque[k];
      }
    });
    size_t loaded = 0;
    for (size_t k = 0; k < p.size(); ++k) {
      ASSERT_EQ(calls_on[k], 1) << threads << " " << k;
      ASSERT_EQ(seen_f[k], p.f[k]) << threads << " " << k;
      ASSERT_EQ(seen_t[k], p.torque[k]) << threads << " " << k;
      loaded += p.f[k].squaredNorm() > 0.0;
    }
    EXPECT_GT(loaded, p.size() / 2) << "most particles should touch another";
    EXPECT_EQ(ranges, 2 * threads);
  }
}

// A thread's rows receive reactions from lower threads only below reach_: every listed partner
// of the rows before i lies below reach_[i].
TEST(PairForceTest, ReachBoundsEveryEarlierRowsPartners) {
  std::mt19937_64 rng(2);
  Particles p;
  for (int k = 0; k < 2000; ++k) {
    p.Add(Vec3(0.05 * Uniform01(rng), 0.02 * Uniform01(rng), 0.01 * Uniform01(rng)), Vec3::Zero(),
          Vec3::Zero(), 0.002, 1000.0);
  }
  NeighborList list(0.0004, true);
  list.Build(p, {}, 2);
  uint32_t max_j = 0;
  bool tight = false;
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_GE(list.reach_[i], max_j) << i;
    tight |= list.reach_[i] == max_j && max_j > 0;
    for (uint32_t s = list.start_[i]; s < list.start_[i + 1]; ++s) {
      max_j = std::max(max_j, list.j_[s] + 1);
    }
  }
  EXPECT_EQ(list.reach_[p.size()], max_j);
  EXPECT_TRUE(tight);
}

// Cells are numbered along the longest axis of the bed slowest: sorted by cell, the particles of
// a box 5 x 2 x 1 run along x.
TEST(PairForceTest, CellOrderRunsAlongTheLongestAxis) {
  std::mt19937_64 rng(4);
  std::vector<Vec3> x;
  for (int k = 0; k < 3000; ++k) {
    x.emplace_back(0.05 * Uniform01(rng), 0.02 * Uniform01(rng), 0.01 * Uniform01(rng));
  }
  CellGrid g;
  g.Bin(x, 0.002);
  for (size_t k = 1; k < g.order.size(); ++k) {
    const uint32_t a = g.order[k - 1], b = g.order[k];
    ASSERT_LE(g.CellCoord(x[a][0], 0), g.CellCoord(x[b][0], 0)) << k;
    if (g.CellCoord(x[a][0], 0) == g.CellCoord(x[b][0], 0)) {
      ASSERT_LE(g.CellCoord(x[a][1], 1), g.CellCoord(x[b][1], 1)) << k;
    }
  }
}

}  // namespace
}  // namespace dem

namespace dem {
namespace {

// The rough-wall candidate lists, built in thread blocks, are those of a brute-force search over
// every wall sphere, and the same for 1, 2 and 3 threads.
TEST(RoughWallContactsTest, ParallelBuildMatchesBruteForceForAnyThreadCount) {
  const double R = 0.03, dw = 0.002, d = 0.003, skin = 0.0006;
  auto wall = std::make_shared<RoughWall>(GenerateRoughWallCentres(R + 0.5 * dw, dw, 7), dw,
                                          0.5 * d + 0.5 * dw + skin);
  std::mt19937_64 rng(9);
  Particles p;
  for (int k = 0; k < 3000; ++k) {  // a shell near the wall and some interior
    Vec3 u(Uniform01(rng) - 0.5, Uniform01(rng) - 0.5, Uniform01(rng) - 0.5);
    const double r = (R - 0.5 * d) * (k % 4 == 0 ? Uniform01(rng) : 0.9 + 0.1 * Uniform01(rng));
    p.Add(r * u.normalized(), Vec3::Zero(), Vec3::Zero(), d, 2500.0);
  }
  const double theta = 0.3;
  std::vector<uint32_t> expected_particles;
  std::vector<uint32_t> expected_count(p.size(), 0);
  for (uint32_t i = 0; i < p.size(); ++i) {
    const Vec3 xt = RotateX(p.x[i], std::cos(theta), -std::sin(theta));
    const double reach = 0.5 * d + 0.5 * dw + skin;
    for (const Vec3& c : wall->centres()) expected_count[i] += (xt - c).norm() <= reach;
    if (expected_count[i] > 0) expected_particles.push_back(i);
  }
  ASSERT_GT(expected_particles.size(), 300u);
  for (int threads : {1, 2, 3}) {
    RoughWallContacts contacts(wall, R, skin, true);
    contacts.Build(p, theta, {}, threads);
    EXPECT_EQ(contacts.particles(), expected_particles) << threads;
    for (uint32_t i = 0; i < p.size(); ++i) {
      ASSERT_EQ(contacts.candidates(i), expected_count[i]) << threads << " " << i;
    }
  }
}

}  // namespace
}  // namespace dem
