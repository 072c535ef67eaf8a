// The guards catch a genuinely unstable integration, non-finite values and escaped particles, each
// with a message naming cause and step.
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "core/engine/world.h"
#include "core/run/stability_guard.h"

namespace dem {
namespace {

TEST(StabilityGuardTest, CatchesAnUnstableTimeStep) {
  // dt = tc: omega dt = pi > 2, beyond Verlet's stability limit for the contact spring.
  WorldConfig c;
  c.dt = c.species.collision_time;
  c.gravity = Vec3::Zero();
  World w(c);
  for (int k = 0; k < 10; ++k) w.AddParticle(Vec3(0.0039 * k, 0, 0), Vec3::Zero(), 0.004);
  GuardLimits limits;
  limits.max_kinetic_energy = 1.0;
  limits.escape_radius = 1.0;
  limits.dt_fraction = 1.0;
  StabilityGuard guard(limits);
  Status s;
  int64_t step = 0;
  for (; step < 100000 && s.ok(); step += 50) {
    w.Run(50);
    s = guard.Check(w.particles(), w.TakeMaxOverlapRatio(), w.KineticEnergy(), w.step_count(),
                    w.time());
  }
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kAborted);
  EXPECT_NE(s.message().find("at step"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("dt_fraction"), std::string::npos);
  EXPECT_LT(step, 2000);
}

TEST(StabilityGuardTest, NamesNonFiniteAndEscapedParticles) {
  Particles p;
  p.Add(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), 0.004, 1000.0);
  GuardLimits limits;
  limits.escape_radius = 0.1;
  StabilityGuard guard(limits);
  EXPECT_TRUE(guard.Check(p, 0.01, 0.0, 7, 0.1).ok());
  p.x[0] = Vec3(0.2, 0, 0);
  Status s = guard.Check(p, 0.01, 0.0, 7, 0.1);
  EXPECT_NE(s.message().find("escaped"), std::string::npos) << s.message();
  p.v[0][1] = std::numeric_limits<double>::quiet_NaN();
  s = guard.Check(p, 0.01, 0.0, 7, 0.1);
  EXPECT_NE(s.message().find("non-finite"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("step 7"), std::string::npos) << s.message();
  GuardLimits coarse;
  coarse.dt_fraction = 3.0;
  EXPECT_FALSE(StabilityGuard(coarse).CheckResolution(0, 0.0).ok());
  EXPECT_TRUE(StabilityGuard(GuardLimits()).CheckResolution(0, 0.0).ok());
}

}  // namespace
}  // namespace dem
