// Initial placement: N particles, diameters in range, no overlap, inside the tumbler, in its lower
// part, deterministic.
#include <cmath>

#include <gtest/gtest.h>

#include "core/engine/neighbor_list.h"
#include "core/scene/bed_placement.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

void ExpectValid(const SimConfig& c, const BedPlacement& b, int64_t n) {
  ASSERT_EQ(b.position.size(), static_cast<size_t>(n));
  Particles p;
  double mean_d = 0.0;
  for (int64_t k = 0; k < n; ++k) {
    ASSERT_GE(b.diameter[k], (1.0 - c.polydispersity) * c.d);
    ASSERT_LE(b.diameter[k], (1.0 + c.polydispersity) * c.d);
    ASSERT_LE(b.position[k].norm() + 0.5 * b.diameter[k], c.tumbler_radius);
    p.Add(b.position[k], Vec3::Zero(), Vec3::Zero(), b.diameter[k], 1.0);
    mean_d += b.diameter[k] / static_cast<double>(n);
  }
  EXPECT_NEAR(mean_d, c.d, 0.01 * c.d);
  NeighborList list(0.0, false);
  list.Build(p, {}, 1);
  for (uint32_t i = 0; i < p.size(); ++i)
    for (uint32_t s = list.start_[i]; s < list.start_[i + 1]; ++s) {
      const uint32_t j = list.j_[s];
      ASSERT_GE((p.x[i] - p.x[j]).norm(), p.radius[i] + p.radius[j]) << i << " " << j;
    }
}

TEST(SceneSetupTest, RandomPlacementWithoutOverlapInTheLowerPart) {
  SimConfig c;  // bench-4mm
  const int64_t n = BedParticleCount(c);
  StatusOr<BedPlacement> b = PlaceBed(c, n);
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE(b->lattice);
  ExpectValid(c, *b, n);
  double max_z = -1.0;
  for (const Vec3& x : b->position) max_z = std::max(max_z, x[2]);
  EXPECT_LT(max_z, 0.5 * c.tumbler_radius);  // loose packing 0.3 of a 30% fill: lower 3/4
  StatusOr<BedPlacement> again = PlaceBed(c, n);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->position[n - 1], b->position[n - 1]);
}

TEST(SceneSetupTest, HighFillFallsBackGracefully) {
  SimConfig c;
  c.d = 0.006;
  c.fill = 0.8;  // 0.48 solid fraction of the whole sphere: beyond random sequential addition
  const int64_t n = BedParticleCount(c);
  StatusOr<BedPlacement> b = PlaceBed(c, n);
  ASSERT_TRUE(b.ok()) << b.status().message();
  ExpectValid(c, *b, n);
  c.fill = 0.99;
  c.packing = 0.74;
  EXPECT_FALSE(PlaceBed(c, BedParticleCount(c)).ok());
}

}  // namespace
}  // namespace dem
