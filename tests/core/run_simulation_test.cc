// End-to-end RunSimulation on a small scene: counts, finite state inside the tumbler, outputs filled,
// cancellation, and the stability guard on a time step that is far too coarse.
#include "core/run.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "core/sim_config.h"

namespace dem {
namespace {

SimConfig SmallScene() {
  SimConfig c;
  c.tumbler_radius = 0.07;
  c.d = 0.008;
  c.fill = 0.1;
  c.settle_time = 0.1;
  c.warmup_revolutions = 0.01;
  c.sample_revolutions = 0.01;
  c.threads = 2;
  c.outputs.frame_interval = 0.01;
  return c;
}

class CountingObserver : public RunObserver {
 public:
  void OnProgress(const RunProgress& p) override { ++progress; last = p; }
  void OnFrame(const FieldFrame& f) override { ++frames; }
  bool StopRequested() override { return stop_after >= 0 && ++polls > stop_after; }
  int progress = 0, frames = 0, polls = 0, stop_after = -1;
  RunProgress last;
};

TEST(RunSimulationTest, SmallSceneProducesConsistentOutput) {
  const SimConfig c = SmallScene();
  CountingObserver obs;
  StatusOr<RunOutput> r = RunSimulation(c, &obs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const RunOutput& o = *r;
  EXPECT_EQ(o.particle_count, BedParticleCount(c));
  EXPECT_EQ(o.position.size(), 3u * o.particle_count);
  EXPECT_EQ(o.diameter.size(), static_cast<size_t>(o.particle_count));
  for (int64_t i = 0; i < o.particle_count; ++i) {
    const double x = o.position[3 * i], y = o.position[3 * i + 1], z = o.position[3 * i + 2];
    ASSERT_TRUE(std::isfinite(x) && std::isfinite(y) && std::isfinite(z));
    EXPECT_LT(std::sqrt(x * x + y * y + z * z), c.tumbler_radius);
    EXPECT_GE(o.diameter[i], 0.95 * c.d);
    EXPECT_LE(o.diameter[i], 1.05 * c.d);
  }
  EXPECT_GT(o.steps, 0);
  EXPECT_NEAR(o.dt, 2e-6, 1e-18);
  EXPECT_GT(o.kn_nominal, 0.0);
  EXPECT_NEAR(o.gamma_n, -std::log(0.87) / 1e-4, 1e-9);
  EXPECT_GT(o.max_overlap_ratio, 0.0);
  EXPECT_LT(o.max_overlap_ratio, 0.05);
  EXPECT_GT(o.settle_time_s, 0.0);
  EXPECT_LE(o.settle_time_s, c.settle_time + 1e-9);
  EXPECT_GT(o.particle_steps_per_second, 0.0);
  EXPECT_GT(o.kinetic_energy_j, 0.0);
  EXPECT_EQ(o.threads, 1);  // 321 particles: one thread per 2,000 at most
  EXPECT_EQ(o.wall_particle_count, 0);
  EXPECT_GT(obs.progress, 0);
  EXPECT_GT(obs.frames, 0);
  ASSERT_GT(o.fields.nx, 0);
  int64_t total = 0;
  for (int64_t s : o.fields.samples) total += s;
  EXPECT_GT(total, 0);
}

TEST(RunSimulationTest, StopRequestCancels) {
  SimConfig c = SmallScene();
  CountingObserver obs;
  obs.stop_after = 3;
  StatusOr<RunOutput> r = RunSimulation(c, &obs);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
}

TEST(RunSimulationTest, CoarseTimeStepIsAbortedNamingTheStep) {
  SimConfig c = SmallScene();
  c.dt_fraction = 3.0;
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kAborted);
  EXPECT_NE(r.status().message().find("step"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("dt_fraction"), std::string::npos);
}

}  // namespace
}  // namespace dem
