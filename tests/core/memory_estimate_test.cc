// EstimateJobMemory: the grid term's scaling, the issue's huge example, growth with the counts and
// with the outputs asked for, and a real run's peak resident set against the estimate (in a fresh
// process: the peak is process-wide and only grows).
#include "core/run/memory_estimate.h"

#include <unistd.h>

#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/analysis/mean_fields.h"
#include "core/run/run_simulation.h"
#include "core/scene/sim_config.h"

namespace dem {
namespace {

SimConfig Scene(double d, double grid_cell) {
  SimConfig c;
  c.d = d;
  c.threads = 2;
  c.outputs.grid_cell = grid_cell;
  return c;
}

JobMemoryEstimate Estimate(const SimConfig& c) {
  return EstimateJobMemory(c, BedParticleCount(c), EstimatedWallParticleCount(c));
}

TEST(MemoryEstimateTest, GridTermScalesWithTheCubeOfDOverTheCell) {
  const SimConfig coarse = Scene(0.004, 0.002);
  const SimConfig fine = Scene(0.004, 0.001);
  const JobMemoryEstimate a = Estimate(coarse), b = Estimate(fine);
  const int64_t n = 2 * GridHalfCells(coarse.tumbler_radius, 0.002) + 1;
  EXPECT_EQ(a.grid_cells, n * n * n);
  // (D / h)^3, to the rounding of an odd count per axis.
  const double expected = std::pow(2.0 * coarse.tumbler_radius / 0.002, 3);
  EXPECT_NEAR(static_cast<double>(a.grid_cells) / expected, 1.0, 0.05);
  EXPECT_NEAR(static_cast<double>(b.grid_bytes) / static_cast<double>(a.grid_bytes), 8.0, 0.4);
  // Five doubles and a count per cell, and the same particles either way.
  EXPECT_EQ(a.grid_bytes, a.grid_cells * 48);
  EXPECT_EQ(a.bed_particles_bytes, b.bed_particles_bytes);
  EXPECT_GT(b.total_bytes() - a.total_bytes(), b.grid_bytes - a.grid_bytes);
}

TEST(MemoryEstimateTest, TheIssuesExampleIsHuge) {
  // Tumbler 0.5 m, d = 0.5 mm, grid cell 0.25 mm: 2,001^3 = 8.0e9 cells.
  SimConfig c = Scene(0.0005, 0.00025);
  c.tumbler_radius = 0.25;
  const JobMemoryEstimate e = Estimate(c);
  EXPECT_NEAR(static_cast<double>(e.grid_cells), 8.0e9, 0.05e9);
  EXPECT_GT(e.grid_bytes, int64_t{380} * 1000 * 1000 * 1000);
  EXPECT_GT(e.total_bytes(), int64_t{500} * 1000 * 1000 * 1000);
  const std::string text = e.Describe();
  EXPECT_NE(text.find("mean-field grid"), std::string::npos) << text;
  EXPECT_TRUE(text.find(" GB") != std::string::npos || text.find(" TB") != std::string::npos)
      << text;
}

TEST(MemoryEstimateTest, GrowsWithTheParticleCounts) {
  const SimConfig c = Scene(0.002, 0.004);
  const int64_t n = BedParticleCount(c);
  const int64_t small = EstimateJobMemory(c, n, 0).total_bytes();
  const int64_t twice = EstimateJobMemory(c, 2 * n, 0).total_bytes();
  EXPECT_GT(twice, small);
  // Each bed particle costs hundreds of bytes (bench/RESULTS.md: 430 to 850 for the engine alone).
  EXPECT_GT(static_cast<double>(twice - small) / static_cast<double>(n), 400.0);
  EXPECT_LT(static_cast<double>(twice - small) / static_cast<double>(n), 2000.0);
  SimConfig rough = c;
  rough.roughness = 0.001;
  const int64_t w = EstimatedWallParticleCount(rough);
  ASSERT_GT(w, 0);
  EXPECT_LT(EstimateJobMemory(rough, n, w).total_bytes(),
            EstimateJobMemory(rough, n, 2 * w).total_bytes());
  const JobMemoryEstimate e = EstimateJobMemory(rough, n, w);
  EXPECT_GE(e.wall_particles_bytes, w * 28);  // centre and bin entry
}

TEST(MemoryEstimateTest, TurningOutputsOffLowersIt) {
  const SimConfig all = Scene(0.002, 0.002);
  const int64_t full = Estimate(all).total_bytes();
  auto without = [&](auto change) {
    SimConfig c = all;
    change(c.outputs);
    return Estimate(c).total_bytes();
  };
  EXPECT_LT(without([](OutputConfig& o) {
              o.mean_fields = o.trajectories = o.topography = o.wall_profiles = false;
            }),
            full);
  EXPECT_LT(without([](OutputConfig& o) { o.recirculation = o.band = false; }), full);
  EXPECT_LT(without([](OutputConfig& o) { o.band = false; }), full);
  EXPECT_LT(without([](OutputConfig& o) { o.wall_profiles = false; }), full);
  EXPECT_LT(without([](OutputConfig& o) { o.final_particles = false; }), full);
  const int64_t none = without([](OutputConfig& o) {
    o = OutputConfig();
    o.final_particles = o.mean_fields = o.trajectories = o.topography = o.wall_profiles = false;
    o.recirculation = o.band = false;
  });
  const JobMemoryEstimate bare = [&] {
    SimConfig c = all;
    c.outputs.mean_fields = c.outputs.recirculation = c.outputs.band = false;
    return Estimate(c);
  }();
  EXPECT_EQ(bare.grid_bytes, 0);
  // Everything the outputs held goes: the grid and its copies at least.
  EXPECT_GE(full - none, 2 * Estimate(all).grid_bytes) << Estimate(all).Describe();
}

TEST(MemoryEstimateTest, KeptFramesCountOnlyWhenKept) {
  SimConfig c = Scene(0.004, 0.002);
  c.sample_revolutions = 10.0;  // 40 s: 161 frames
  const int64_t n = BedParticleCount(c);
  MemoryEstimateOptions none;
  none.kept_frames = 0;
  const JobMemoryEstimate kept = EstimateJobMemory(c, n, 0);
  const JobMemoryEstimate dropped = EstimateJobMemory(c, n, 0, none);
  EXPECT_EQ(dropped.frames_bytes, 0);
  const int64_t slice = 71 * 71;  // 2 mm cells across 14 cm
  EXPECT_GE(kept.frames_bytes, 161 * 3 * slice * 4);
}

long StatusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::strlen(key));
  return -1;
}

// A scene whose grid (0.5 d) outweighs its bed, with every output on and a protocol of a few
// hundred steps: a falling bed, whose lists are shorter than a settled bed's (bench/RESULTS.md has
// settled ones).
SimConfig RunScene() {
  SimConfig c = Scene(0.004, 0.002);
  c.collision_time = 5e-4;  // the fast preset
  c.dt_fraction = 10.0;
  c.settle_time = 0.01;
  c.warmup_revolutions = 0.0;
  c.sample_revolutions = 0.01;
  return c;
}

constexpr const char* kChildEnv = "DEM_MEMORY_ESTIMATE_CHILD";

// Runs only in the process RssGrowthOfARealRunStaysWithinTheEstimate starts: the peak resident
// set above what the process held just before the job, and the estimate.
TEST(MemoryEstimateChild, Run) {
  if (std::getenv(kChildEnv) == nullptr) GTEST_SKIP() << "run by RssGrowthOf...";
  const SimConfig c = RunScene();
  {
    std::ofstream clear("/proc/self/clear_refs");  // VmHWM back to VmRSS
    clear << "5";
  }
  const long before = StatusKb("VmRSS:");
  StatusOr<RunOutput> r = RunSimulation(c, nullptr);
  const long peak = StatusKb("VmHWM:");
  ASSERT_TRUE(r.ok()) << r.status().message();
  std::printf("memory-child growth_kb=%ld estimate_kb=%lld\n", peak - before,
              static_cast<long long>(Estimate(c).total_bytes() / 1024));
}

TEST(MemoryEstimateTest, RssGrowthOfARealRunStaysWithinTheEstimate) {
  char self[PATH_MAX];
  const ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  ASSERT_GT(len, 0);
  self[len] = '\0';
  setenv(kChildEnv, "1", 1);
  const std::string command = std::string(self) + " --gtest_filter=MemoryEstimateChild.Run 2>&1";
  FILE* child = popen(command.c_str(), "r");
  unsetenv(kChildEnv);
  ASSERT_NE(child, nullptr);
  std::string output;
  char buf[4096];
  while (fgets(buf, sizeof buf, child) != nullptr) output += buf;
  ASSERT_EQ(pclose(child), 0) << output;
  long growth_kb = 0;
  long long estimate_kb = 0;
  const size_t at = output.find("memory-child ");
  ASSERT_NE(at, std::string::npos) << output;
  ASSERT_EQ(std::sscanf(output.c_str() + at, "memory-child growth_kb=%ld estimate_kb=%lld",
                        &growth_kb, &estimate_kb),
            2)
      << output;
  std::printf("%s", output.substr(at).c_str());
  // The estimate covers the run (it has no result file nor checkpoint to write here, which the
  // estimate's fixed part counts) and is not far above it.
  EXPECT_LE(growth_kb, estimate_kb) << output;
  EXPECT_GE(static_cast<double>(growth_kb), 0.6 * static_cast<double>(estimate_kb)) << output;
}

}  // namespace
}  // namespace dem
