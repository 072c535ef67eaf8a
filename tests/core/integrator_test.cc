// The integrator's passes (core/engine/integrator.h) against the kick-drift formula written out
// per particle: the four-at-a-time loop and the one-by-one rest must give exactly those bits, for
// ranges that start and end anywhere in a group of four. Also the pack helpers they use
// (core/engine/simd.h), whose shuffles a wrong immediate would break without any other test
// noticing at once.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/engine/integrator.h"
#include "core/engine/particles.h"
#include "core/engine/simd.h"

namespace dem {
namespace {

Particles RandomParticles(size_t n, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto vec = [&] { return Vec3(u(*rng), u(*rng), u(*rng)); };
  Particles p;
  for (size_t i = 0; i < n; ++i) {
    p.Add(0.05 * vec(), vec(), 10.0 * vec(), 0.002 * (1.5 + u(*rng)), 2500.0);
    p.f.back() = 1e-3 * vec();
    p.torque.back() = 1e-7 * vec();
  }
  return p;
}

// What one particle's kicks and drift must give (the formula of integrator.h's header).
struct Expected {
  Vec3 x, v, w;
  double d2;
};
Expected Formula(const Particles& p, const std::vector<Vec3>& x_ref, size_t i, double dt,
                 const Vec3& g, int kicks, bool rotation, bool drift) {
  const double h = 0.5 * dt;
  Expected e{p.x[i], p.v[i], p.w[i], 0.0};
  for (int k = 0; k < kicks; ++k) {
    for (int c = 0; c < 3; ++c) {
      e.v[c] = VelocityVerlet::HalfKick(e.v[c], h * p.inv_mass[i], p.f[i][c], h, g[c]);
      if (rotation) e.w[c] = VelocityVerlet::HalfSpin(e.w[c], h * p.inv_inertia[i], p.torque[i][c]);
    }
  }
  if (drift) {
    double d[3];
    for (int c = 0; c < 3; ++c) {
      e.x[c] = std::fma(dt, e.v[c], e.x[c]);
      d[c] = e.x[c] - x_ref[i][c];
    }
    e.d2 = std::fma(d[2], d[2], std::fma(d[1], d[1], d[0] * d[0]));
  }
  return e;
}

// Success, or the first particle or figure that differs from Formula.
template <bool kRotation, int kKicks, bool kDrift>
::testing::AssertionResult CheckRange(size_t begin, size_t end) {
  std::mt19937 rng(static_cast<unsigned>(17 + begin * 31 + end));
  const size_t n = 23;  // five groups of four and three more
  Particles p = RandomParticles(n, &rng);
  std::vector<Vec3> x_ref = p.x;
  for (Vec3& x : x_ref) x += Vec3(1e-4, -2e-4, 3e-4) * std::uniform_real_distribution<>(0, 1)(rng);
  const double dt = 1e-5;
  const Vec3 g(0.3, -9.81, 0.7);
  const VelocityVerlet vv(dt, g);
  const Particles before = p;
  double d2 = 0.0;
  if (kDrift) {
    d2 = vv.KickDriftRange<kRotation, kKicks>(p, x_ref, begin, end);
  } else {
    vv.KickRange<kRotation>(p, begin, end);
  }
  double max_d2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const bool inside = i >= begin && i < end;
    const Expected e = inside ? Formula(before, x_ref, i, dt, g, kKicks, kRotation, kDrift)
                              : Expected{before.x[i], before.v[i], before.w[i], 0.0};
    if (inside) max_d2 = std::max(max_d2, e.d2);
    for (int c = 0; c < 3; ++c) {
      if (p.x[i][c] != e.x[c] || p.v[i][c] != e.v[c] || p.w[i][c] != e.w[c])
        return ::testing::AssertionFailure()
               << "particle " << i << ", component " << c << ", range [" << begin << ", " << end
               << "): x " << p.x[i][c] << " / " << e.x[c] << ", v " << p.v[i][c] << " / " << e.v[c]
               << ", w " << p.w[i][c] << " / " << e.w[c];
    }
  }
  if (d2 != max_d2)
    return ::testing::AssertionFailure() << "max |x - x_ref|^2 " << d2 << " against " << max_d2
                                         << " on [" << begin << ", " << end << ")";
  if (kDrift && end > begin && !(d2 > 0.0))
    return ::testing::AssertionFailure() << "no displacement on [" << begin << ", " << end << ")";
  return ::testing::AssertionSuccess();
}

TEST(IntegratorTest, EveryPassGivesTheFormulaBitsOnAnyRange) {
  for (size_t begin : std::vector<size_t>{0, 1, 2, 3, 5, 22, 23}) {
    for (size_t end = begin; end <= 23; ++end) {
      EXPECT_TRUE((CheckRange<true, 1, true>(begin, end)));
      EXPECT_TRUE((CheckRange<true, 2, true>(begin, end)));
      EXPECT_TRUE((CheckRange<false, 1, true>(begin, end)));
      EXPECT_TRUE((CheckRange<false, 2, true>(begin, end)));
      EXPECT_TRUE((CheckRange<true, 1, false>(begin, end)));
      EXPECT_TRUE((CheckRange<false, 1, false>(begin, end)));
    }
  }
}

// The largest displacement is found wherever it lies in a group of four, and a NaN position is
// passed over as std::max passes it (the stability guard reports NaN; the rebuild test must not
// turn it into a number).
TEST(IntegratorTest, LargestDisplacementFromAnyLaneAndNaNPassedOver) {
  std::mt19937 rng(5);
  const size_t n = 12;
  const VelocityVerlet vv(1e-5, Vec3::Zero());
  for (size_t far = 0; far < n; ++far) {
    Particles p = RandomParticles(n, &rng);
    for (size_t i = 0; i < n; ++i) {
      p.v[i].setZero();
      p.f[i].setZero();
    }
    std::vector<Vec3> x_ref = p.x;
    x_ref[far] += Vec3(0.0, 0.0, 0.25);
    EXPECT_DOUBLE_EQ(vv.KickDriftRange<false>(p, x_ref, 0, n), 0.0625) << far;
  }
  Particles p = RandomParticles(n, &rng);
  std::vector<Vec3> x_ref = p.x;
  x_ref[6] += Vec3(0.5, 0.0, 0.0);
  p.x[1][0] = std::nan("");
  for (size_t i = 0; i < n; ++i) {
    p.v[i].setZero();
    p.f[i].setZero();
  }
  EXPECT_DOUBLE_EQ(vv.KickDriftRange<false>(p, x_ref, 0, n), 0.25);
}

#if defined(DEM_HAVE_VEC3X4)
TEST(SimdTest, Vec3PackHelpersMoveEachLaneWhereItBelongs) {
  using simd::Pack;
  // Four Vec3s, component c of particle k = 10 k + c, as they lie in memory.
  double flat[12];
  for (int k = 0; k < 4; ++k)
    for (int c = 0; c < 3; ++c) flat[3 * k + c] = 10.0 * k + c;
  Pack axes[3];
  simd::AxesOfVec3x4(simd::Load(flat), simd::Load(flat + 4), simd::Load(flat + 8), axes);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 4; ++k) EXPECT_EQ(axes[c][k], 10.0 * k + c) << c << " " << k;

  Pack spread[3];
  simd::SpreadOverVec3x4(Pack{0.0, 1.0, 2.0, 3.0}, spread);
  for (int q = 0; q < 12; ++q) EXPECT_EQ(spread[q / 4][q % 4], q / 3) << q;

  // Rows of an array of 9 Vec3s in any order, the last one included (its load must not read past
  // the end: the sanitizer builds check that).
  std::vector<double> nine(27);
  for (size_t q = 0; q < nine.size(); ++q) nine[q] = static_cast<double>(q);
  const uint32_t idx[4] = {24, 0, 9, 24};
  Pack rows[3];
  simd::GatherVec3(nine.data(), idx, rows);
  for (int c = 0; c < 3; ++c)
    for (int l = 0; l < 4; ++l) EXPECT_EQ(rows[c][l], idx[l] + c) << c << " " << l;
}
#endif

}  // namespace
}  // namespace dem
