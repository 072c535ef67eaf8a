// Rough wall of SPEC "Walls": the generated monolayer (count, no overlap, radius, determinism) and
// the RoughWall grid lookup against brute force.
#include "core/engine/rough_wall.h"
#include "core/scene/rough_wall_generator.h"
#include "core/scene/sim_config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace dem {
namespace {

using Vec3 = Eigen::Vector3d;

constexpr double kR = 0.07;  // tumbler radius of the paper
constexpr uint64_t kSeed = 20240611;

double CentreRadius(double dw) { return kR + 0.5 * dw; }

// Walls are generated once per d_w for the whole file.
const std::vector<Vec3>& Wall(double dw) {
  static std::map<double, std::vector<Vec3>> cache;
  auto it = cache.find(dw);
  if (it == cache.end()) {
    it = cache.emplace(dw, GenerateRoughWallCentres(CentreRadius(dw), dw, kSeed)).first;
  }
  return it->second;
}

struct PairStats {
  double min_distance = std::numeric_limits<double>::infinity();
  size_t touching = 0;  // centres with a neighbour closer than `touch`
};

// Exact minimum pair distance, independent of the generator's and RoughWall's grids: points sorted
// by x, and every pair closer than `cutoff` has |dx| < cutoff, so the sweep stops there. With the
// true brute force (all pairs) when `brute` is set.
PairStats Pairs(const std::vector<Vec3>& p, double cutoff, double touch, bool brute) {
  std::vector<size_t> order(p.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p[a].x() < p[b].x(); });
  std::vector<char> touches(p.size(), 0);
  PairStats s;
  for (size_t u = 0; u < order.size(); ++u) {
    const Vec3& a = p[order[u]];
    for (size_t v = u + 1; v < order.size(); ++v) {
      const Vec3& b = p[order[v]];
      if (!brute && b.x() - a.x() >= cutoff) break;
      const double r = (a - b).norm();
      s.min_distance = std::min(s.min_distance, r);
      if (r < touch) touches[order[u]] = touches[order[v]] = 1;
    }
  }
  s.touching = static_cast<size_t>(std::count(touches.begin(), touches.end(), 1));
  return s;
}

class RoughWallSizes : public ::testing::TestWithParam<double> {};

// The SPEC's target: at least 90% of the hexagonal count (the generator gives 93% to 96% here).
TEST_P(RoughWallSizes, CountAtLeastNinetyPercentOfHexagonal) {
  const double dw = GetParam();
  const double hex = HexagonalWallCount(CentreRadius(dw), dw);
  const double fraction = static_cast<double>(Wall(dw).size()) / hex;
  std::printf("dw = %.1f mm: %zu wall particles, hex %.0f, fraction %.4f\n", dw * 1e3,
              Wall(dw).size(), hex, fraction);
  EXPECT_GE(fraction, 0.90);
  EXPECT_LE(fraction, 1.0);  // hex is an upper bound (Fejes Toth), beyond it something overlaps
  // What submission sizes the job with (demctl list shows it) is never below the generated count.
  SimConfig c;
  c.tumbler_radius = kR;
  c.roughness = dw;
  EXPECT_GE(EstimatedWallParticleCount(c), static_cast<int64_t>(Wall(dw).size()));
}

// No two wall particles overlap: minimum centre distance >= dw, exactly (brute force for 6 mm, the
// x-sweep, which is exact too, for the larger walls). And the monolayer is "just touching": the
// minimum is dw to 1e-3, and nearly every particle touches a neighbour (within 1% of dw).
TEST_P(RoughWallSizes, NoOverlapAndTouching) {
  const double dw = GetParam();
  const std::vector<Vec3>& w = Wall(dw);
  const PairStats s = Pairs(w, 1.01 * dw, 1.01 * dw, /*brute=*/dw >= 0.006);
  std::printf("dw = %.1f mm: min distance / dw = %.12f, touching %.4f\n", dw * 1e3,
              s.min_distance / dw, static_cast<double>(s.touching) / static_cast<double>(w.size()));
  EXPECT_GE(s.min_distance, dw);
  EXPECT_LT(s.min_distance, dw * (1.0 + 1e-3));
  EXPECT_GE(static_cast<double>(s.touching), 0.9 * static_cast<double>(w.size()));
}

// Every centre on the sphere of radius R + dw / 2 (inner surfaces at R).
TEST_P(RoughWallSizes, CentresOnSphereOfRadiusRPlusHalfDw) {
  const double dw = GetParam();
  const double rc = CentreRadius(dw);
  double worst = 0.0;
  for (const Vec3& c : Wall(dw)) worst = std::max(worst, std::abs(c.norm() - rc) / rc);
  EXPECT_LE(worst, 1e-12);
}

// Same seed, same centres bit for bit; another seed gives another (equally valid) wall.
TEST_P(RoughWallSizes, DeterministicForSeed) {
  const double dw = GetParam();
  const std::vector<Vec3> again = GenerateRoughWallCentres(CentreRadius(dw), dw, kSeed);
  const std::vector<Vec3>& first = Wall(dw);
  ASSERT_EQ(again.size(), first.size());
  size_t differing = 0;
  for (size_t k = 0; k < first.size(); ++k)
    differing += (again[k].array() != first[k].array()).any();
  EXPECT_EQ(differing, 0u);

  const std::vector<Vec3> other = GenerateRoughWallCentres(CentreRadius(dw), dw, kSeed + 1);
  EXPECT_GE(static_cast<double>(other.size()), 0.9 * HexagonalWallCount(CentreRadius(dw), dw));
  EXPECT_GE(Pairs(other, 1.01 * dw, dw, false).min_distance, dw);
  bool same = other.size() == first.size();
  for (size_t k = 0; same && k < first.size(); ++k) same = (other[k] == first[k]);
  EXPECT_FALSE(same);
}

INSTANTIATE_TEST_SUITE_P(PaperRoughness, RoughWallSizes, ::testing::Values(0.006, 0.002, 0.001),
                         [](const ::testing::TestParamInfo<double>& i) {
                           return std::to_string(static_cast<int>(std::lround(i.param * 1e3))) +
                                  "mm";
                         });

// The paper quotes 2,300 wall particles for 6 mm. The Fejes Toth bound (N points on a sphere with
// chord >= d: d^2 <= 4 - csc^2(pi N / (6 (N - 2))), unit sphere) allows at most 2,147 at
// rc = 73 mm, so the paper's wall cannot be non-overlapping at R + dw / 2; we ask for >= 85% of it
// and for the bound, which any valid wall meets.
TEST(RoughWallPaper, SixMillimetreCountComparableToPaper) {
  const double dw = 0.006;
  const double rc = CentreRadius(dw);
  const double n = static_cast<double>(Wall(dw).size());
  const double chord2 = (dw / rc) * (dw / rc);
  const double bound_rhs =
      4.0 - 1.0 / std::pow(std::sin(std::numbers::pi * n / (6.0 * (n - 2.0))), 2);
  std::printf("6 mm wall: %.0f particles (paper: 2,300, %.1f%%)\n", n, 100.0 * n / 2300.0);
  EXPECT_GE(n, 0.85 * 2300.0);
  EXPECT_GE(bound_rhs, chord2);  // n respects the Fejes Toth bound
  const double paper_rhs =
      4.0 - 1.0 / std::pow(std::sin(std::numbers::pi * 2300.0 / (6.0 * 2298.0)), 2);
  EXPECT_LT(paper_rhs, chord2);  // and 2,300 does not
}

// 4 pi rc^2 / ((sqrt 3 / 2) dw^2): 1,141,681 for the 0.25 mm wall, of which the paper's 1.13
// million is 99%.
TEST(RoughWallPaper, HexagonalCount) {
  EXPECT_NEAR(HexagonalWallCount(0.070125, 0.00025), 1141681.50, 0.01);
  EXPECT_NEAR(HexagonalWallCount(0.073, 0.006), 2147.94, 0.01);
}

TEST(RoughWallGenerator, RejectsBadArguments) {
  EXPECT_THROW(GenerateRoughWallCentres(0.07, 0.0, 1), std::invalid_argument);
  EXPECT_THROW(GenerateRoughWallCentres(0.07, -0.001, 1), std::invalid_argument);
  EXPECT_THROW(GenerateRoughWallCentres(0.001, 0.002, 1), std::invalid_argument);
  EXPECT_THROW(GenerateRoughWallCentres(std::nan(""), 0.002, 1), std::invalid_argument);
}

// ---- RoughWall lookup
// ----------------------------------------------------------------------------

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

Vec3 RandomDirection(std::mt19937_64& rng) {
  for (;;) {
    const Vec3 v(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
    const double n = v.norm();
    if (n > 0.1 && n <= 1.0) return v / n;
  }
}

// ForEachWithin returns exactly the brute-force set, for random points inside, near and outside the
// wall and random radii up to `over` times the maximum, in the same order on every call.
// `max_query_radius` of 0.1 mm on the 1 mm wall forces the memory cap (cell far above the radius).
void ExpectLookupMatchesBruteForce(double dw, double max_query_radius, int queries,
                                   double over = 1.0) {
  const std::vector<Vec3>& centres = Wall(dw);
  const RoughWall wall(centres, dw, max_query_radius);
  ASSERT_EQ(wall.size(), centres.size());
  std::mt19937_64 rng(7);
  size_t hits = 0, nonempty = 0;
  for (int q = 0; q < queries; ++q) {
    // A third near a wall centre, a third anywhere near the wall sphere, a third anywhere in and
    // around the tumbler (mostly far from every centre).
    const double rc = CentreRadius(dw);
    Vec3 p;
    if (q % 3 == 0) {
      const size_t k = static_cast<size_t>(rng() % centres.size());
      p = centres[k] + Uniform(rng, 0.0, 1.2 * max_query_radius) * RandomDirection(rng);
    } else if (q % 3 == 1) {
      p = (rc + Uniform(rng, -1.2, 1.2) * max_query_radius) * RandomDirection(rng);
    } else {
      p = Uniform(rng, 0.0, 1.5 * rc) * RandomDirection(rng);
    }
    const double radius =
        over * (q % 4 < 2 ? max_query_radius : Uniform(rng, 0.0, max_query_radius));
    std::vector<uint32_t> got, got_again, want;
    wall.ForEachWithin(p, radius, [&](uint32_t k) { got.push_back(k); });
    wall.ForEachWithin(p, radius, [&](uint32_t k) { got_again.push_back(k); });
    for (size_t k = 0; k < centres.size(); ++k) {
      if ((centres[k] - p).squaredNorm() <= radius * radius)
        want.push_back(static_cast<uint32_t>(k));
    }
    ASSERT_EQ(got, got_again);
    std::sort(got.begin(), got.end());
    ASSERT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end())
        << "duplicate at query " << q;
    ASSERT_EQ(got, want) << "query " << q;
    hits += want.size();
    nonempty += !want.empty();
  }
  // The queries are not vacuous: a good part of them find wall particles.
  std::printf("dw %.1f mm, max radius %.2f mm: %zu of %d queries found %zu wall particles\n",
              dw * 1e3, max_query_radius * 1e3, nonempty, queries, hits);
  EXPECT_GE(nonempty, static_cast<size_t>(queries / 5));
  EXPECT_GE(hits, nonempty);
}

TEST(RoughWallLookup, MatchesBruteForceSixMillimetre) {
  ASSERT_NO_FATAL_FAILURE(
      ExpectLookupMatchesBruteForce(0.006, 0.5 * 0.0021 + 0.003 + 0.0005, 3000));
}

TEST(RoughWallLookup, MatchesBruteForceTwoMillimetre) {
  ASSERT_NO_FATAL_FAILURE(
      ExpectLookupMatchesBruteForce(0.002, 0.5 * 0.0021 + 0.001 + 0.0002, 2000));
}

TEST(RoughWallLookup, MatchesBruteForceWithMemoryCap) {
  ASSERT_NO_FATAL_FAILURE(ExpectLookupMatchesBruteForce(0.001, 1e-4, 1000));
  ExpectLookupMatchesBruteForce(0.001, 0.0015, 1000);
}

// A radius above the one the wall was built for (a larger skin than the grid's cell; the 6 mm
// wall's queries of 6.1 mm below found the lookup's assert on it) widens the search instead of
// missing centres.
TEST(RoughWallLookup, RadiiAboveTheBuiltMaximumWidenTheSearch) {
  ASSERT_NO_FATAL_FAILURE(ExpectLookupMatchesBruteForce(0.002, 0.5 * 0.0021 + 0.001, 1000, 3.0));
  ASSERT_NO_FATAL_FAILURE(ExpectLookupMatchesBruteForce(0.006, 0.005, 500, 1.3));
}

// A wall of non-finite centres, or centres too far apart for a finite box, is refused before its
// binning casts them.
TEST(RoughWallLookup, RefusesNonFiniteCentres) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(RoughWall({Vec3(0, 0, 0), Vec3(std::nan(""), 0, 0)}, 0.002, 0.003),
               std::invalid_argument);
  EXPECT_THROW(RoughWall({Vec3(inf, 0, 0)}, 0.002, 0.003), std::invalid_argument);
  EXPECT_THROW(RoughWall({Vec3(-1e308, 0, 0), Vec3(1e308, 0, 0)}, 0.002, 0.003),
               std::invalid_argument);
  const RoughWall far({Vec3(-1e300, 0, 0), Vec3(1e300, 0, 0)}, 0.002, 0.003);
  int calls = 0;
  far.ForEachWithin(Vec3(1e300, 0, 0), 0.003, [&](uint32_t) { ++calls; });
  far.ForEachWithin(Vec3::Zero(), std::nan(""), [&](uint32_t) { ++calls; });
  far.ForEachWithin(Vec3::Zero(), inf, [&](uint32_t) { ++calls; });
  EXPECT_EQ(calls, 3);  // itself, nothing for NaN, both for an infinite radius
}

// Degenerate inputs stay defined: an empty wall, and queries far outside or not finite find
// nothing.
TEST(RoughWallLookup, EmptyWallAndFarOrNonFiniteQueries) {
  const RoughWall empty({}, 0.002, 0.003);
  int calls = 0;
  empty.ForEachWithin(Vec3::Zero(), 0.003, [&](uint32_t) { ++calls; });
  EXPECT_EQ(calls, 0);

  const RoughWall wall(Wall(0.006), 0.006, 0.005);
  const double inf = std::numeric_limits<double>::infinity();
  for (const Vec3& p : {Vec3(1e30, 0, 0), Vec3(-1e30, -1e30, 5), Vec3(std::nan(""), 0, 0),
                        Vec3(inf, -inf, 0), Vec3(0, 0, 0)}) {
    wall.ForEachWithin(p, 0.005, [&](uint32_t) { ++calls; });
  }
  EXPECT_EQ(calls, 0);
  // A point on the wall sphere finds itself and its touching neighbours.
  wall.ForEachWithin(wall.centre(0), 0.0061, [&](uint32_t) { ++calls; });
  EXPECT_GE(calls, 3);
}

}  // namespace
}  // namespace dem
