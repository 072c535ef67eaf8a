// The smooth sphere wall's law in SIMD lanes (SmoothSphereWall::AddForces, core/engine/walls.h)
// against the one-contact path that the other walls take (ApplyWallContact): forces, torques,
// springs and the largest overlap ratio, over several calls so that springs grow, turn and are
// cleared when a particle leaves the wall. Counts that fill no pack, several packs and more than
// one chunk of touching candidates.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/engine/contact_law.h"
#include "core/engine/particles.h"
#include "core/engine/species.h"
#include "core/engine/walls.h"

namespace dem {
namespace {

// The paper's wall contact (tc 1e-4 s, e 0.87, wall friction as the species has it).
ContactParams WallParams() {
  Species s;
  s.collision_time = 1e-4;
  s.restitution = 0.87;
  s.wall_friction = 0.5;
  return WallContactParams(s);
}

// Particles around the inside of a 7 cm sphere, about two in three pressed into it.
Particles NearTheWall(size_t n, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  for (size_t i = 0; i < n; ++i) {
    Vec3 dir(u(*rng), u(*rng), u(*rng));
    dir.normalize();
    const double d = 0.002 * (1.0 + 0.5 * u(*rng));
    const double gap = 2e-5 * (u(*rng) + 0.5);  // > 0: overlapping the wall
    p.Add((0.07 - 0.5 * d + gap) * dir, Vec3(u(*rng), u(*rng), u(*rng)),
          100.0 * Vec3(u(*rng), u(*rng), u(*rng)), d, 2500.0);
  }
  return p;
}

TEST(SmoothWallTest, PackedLawMatchesOneContactAtATime) {
  const ContactParams c = WallParams();
  const double dt = 2e-6;
  const Vec3 omega(0.0, 1.5708, 0.0);
  for (size_t n : {1, 3, 4, 7, 64, 150}) {
    std::mt19937 rng(static_cast<unsigned>(n));
    Particles p = NearTheWall(n, &rng);
    SmoothSphereWall wall;
    wall.radius = 0.07;
    wall.zeta.assign(n, Vec3::Zero());
    wall.SelectCandidates(p, 1e-3);
    ASSERT_EQ(wall.candidates.size(), n);
    std::vector<Vec3> zeta(n, Vec3::Zero());  // the one-contact path's springs
    size_t touched = 0;
    for (int call = 0; call < 5; ++call) {
      for (size_t i = 0; i < n; ++i) p.x[i] += 2e-6 * p.v[i];  // springs grow and turn
      if (call == 3) p.x[0] *= 0.99;                           // one leaves the wall
      Particles q = p;                                         // the reference
      for (size_t i = 0; i < n; ++i) {
        p.f[i].setZero();
        p.torque[i].setZero();
        q.f[i].setZero();
        q.torque[i].setZero();
      }
      double ratio = 0.0, ratio_ref = 0.0;
      wall.AddForces<true>(c, dt, omega, 0, n, p, &ratio);
      for (size_t i = 0; i < n; ++i) {
        const double dist = q.x[i].norm();
        const double delta = dist + q.radius[i] - wall.radius;
        if (delta <= 0.0) {
          zeta[i].setZero();
          continue;
        }
        ++touched;
        const Vec3 out = q.x[i] / dist;
        const Vec3 normal = -out;
        const Vec3 wall_velocity = omega.cross(wall.radius * out);
        ApplyWallContact<true>(c, dt, normal.data(), delta, wall_velocity.data(), 2.0 * q.radius[i],
                               i, q, &zeta[i], &ratio_ref);
      }
      double fscale = 0.0, tscale = 0.0, zscale = 0.0;
      for (size_t i = 0; i < n; ++i) {
        fscale = std::max(fscale, q.f[i].norm());
        tscale = std::max(tscale, q.torque[i].norm());
        zscale = std::max(zscale, zeta[i].norm());
      }
      for (size_t i = 0; i < n; ++i) {
        ASSERT_LE((p.f[i] - q.f[i]).norm(), 1e-12 * fscale) << n << " " << call << " " << i;
        ASSERT_LE((p.torque[i] - q.torque[i]).norm(), 1e-12 * tscale)
            << n << " " << call << " " << i;
        ASSERT_LE((wall.zeta[i] - zeta[i]).norm(), 1e-12 * zscale) << n << " " << call << " " << i;
      }
      EXPECT_NEAR(ratio, ratio_ref, 1e-12 * ratio_ref) << n << " " << call;
    }
    EXPECT_GT(touched, 5 * n / 2) << "most particles should touch the wall";
    EXPECT_EQ(wall.zeta[0], Vec3::Zero()) << "the particle that left keeps no spring";
  }
}

}  // namespace
}  // namespace dem
