// Checkpoints through the real HDF5 files: a job saved at a guard check, at a phase change or at
// the end of sampling, and resumed from that file, ends with the same arrays, bit for bit, as the
// same job run straight through (smooth wall on 1 thread, rough wall on 2).
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/run/run_simulation.h"
#include "server/checkpoint_file.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

// Saves every checkpoint it is offered into its own numbered file, a due one every `every` polls.
class SavingObserver : public RunObserver {
 public:
  SavingObserver(std::string dir, int every) : dir_(std::move(dir)), every_(every) {}
  void OnProgress(const RunProgress&) override {}
  bool CheckpointDue() override { return every_ > 0 && ++polls_ % every_ == 0; }
  void OnCheckpoint(RunState& state) override {
    CheckpointHeader h;
    h.provenance.job_id = "test";
    h.step = state.step();
    h.phase = static_cast<int64_t>(state.phase());
    h.time_s = state.time();
    const std::string path = dir_ + "/cp-" + std::to_string(saved_.size()) + ".h5";
    ASSERT_TRUE(WriteCheckpoint(path, h, state).ok()) << path;
    saved_.push_back({path, state.phase(), state.step()});
  }
  struct Saved {
    std::string path;
    RunPhase phase;
    int64_t step;
  };
  const std::vector<Saved>& saved() const { return saved_; }

 private:
  std::string dir_;
  int every_;
  int64_t polls_ = 0;
  std::vector<Saved> saved_;
};

class NullObserver : public RunObserver {
 public:
  void OnProgress(const RunProgress&) override {}
};

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class T>
bool SameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

void ExpectSameResult(const RunOutput& a, const RunOutput& b, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.list_builds, b.list_builds);
  EXPECT_EQ(a.settle_capped, b.settle_capped);
  EXPECT_TRUE(SameBits(a.position, b.position));
  EXPECT_TRUE(SameBits(a.velocity, b.velocity));
  EXPECT_TRUE(SameBits(a.angular_velocity, b.angular_velocity));
  EXPECT_TRUE(SameBits(a.diameter, b.diameter));
  EXPECT_TRUE(SameBits(a.fields.velocity, b.fields.velocity));
  EXPECT_TRUE(SameBits(a.fields.compacity, b.fields.compacity));
  EXPECT_TRUE(SameBits(a.fields.samples, b.fields.samples));
  ASSERT_EQ(a.observables.trajectories.size(), b.observables.trajectories.size());
  for (size_t k = 0; k < a.observables.trajectories.size(); ++k)
    EXPECT_TRUE(SameBits(a.observables.trajectories[k].path, b.observables.trajectories[k].path));
  EXPECT_TRUE(SameBits(a.observables.band.compacity, b.observables.band.compacity));
  EXPECT_TRUE(SameBits(a.observables.band.initial_compacity, b.observables.band.initial_compacity));
  for (auto [x, y] :
       {std::pair{a.simulated_time_s, b.simulated_time_s},
        {a.max_overlap_ratio, b.max_overlap_ratio},
        {a.kinetic_energy_j, b.kinetic_energy_j},
        {a.max_kinetic_energy_j, b.max_kinetic_energy_j},
        {a.max_centre_radius_m, b.max_centre_radius_m},
        {a.settle_time_s, b.settle_time_s},
        {a.final_skin_m, b.final_skin_m},
        {a.observables.angle_of_repose_deg(), b.observables.angle_of_repose_deg()},
        {a.observables.surface_speed_m_s(), b.observables.surface_speed_m_s()},
        {a.observables.recirculation_time_s(), b.observables.recirculation_time_s()},
        {a.observables.recirculation.time_se_s, b.observables.recirculation.time_se_s},
        {a.observables.recirculation.complete_trips_time_s,
         b.observables.recirculation.complete_trips_time_s},
        {a.observables.band.time_s, b.observables.band.time_s}})
    EXPECT_TRUE(SameBits(x, y)) << x << " vs " << y;
  EXPECT_EQ(a.observables.recirculation.intervals, b.observables.recirculation.intervals);
  EXPECT_EQ(a.observables.recirculation.entries, b.observables.recirculation.entries);
}

SimConfig SmallScene(double d, double fill, double roughness, int threads) {
  SimConfig c;
  c.d = d;
  c.fill = fill;
  c.roughness = roughness;
  c.rpm = 60.0;
  c.collision_time = 5e-4;  // the fast preset
  c.dt_fraction = 10.0;
  c.settle_time = 0.15;
  c.warmup_revolutions = 0.1;
  c.sample_revolutions = 0.25;
  c.threads = threads;
  c.outputs.frame_interval = 0.05;
  c.outputs.band_x_min = -0.03;
  c.outputs.band_x_max = 0.0;
  return c;
}

void ResumeFromEveryKind(const SimConfig& config, int every) {
  testing::TempDir dir;
  SavingObserver saving(dir.path().string(), every);
  StatusOr<RunOutput> straight = RunSimulation(config, &saving);
  ASSERT_TRUE(straight.ok()) << straight.status().message();
  // The saving run is itself the uninterrupted one: saving must not perturb the trajectory.
  NullObserver quiet;
  StatusOr<RunOutput> unsaved = RunSimulation(config, &quiet);
  ASSERT_TRUE(unsaved.ok());
  ExpectSameResult(*unsaved, *straight, "saving a checkpoint changes nothing");

  // One checkpoint of each kind: a guard check while settling, the start of the warm-up (a phase
  // change), a guard check while sampling, and the end of sampling.
  const auto& saved = saving.saved();
  ASSERT_GE(saved.size(), 4u);
  std::vector<size_t> picks;
  auto first = [&](auto pred) {
    for (size_t k = 0; k < saved.size(); ++k)
      if (pred(saved[k])) return k;
    return saved.size();
  };
  picks.push_back(first([](const auto& s) { return s.phase == RunPhase::kSettling; }));
  picks.push_back(first([](const auto& s) { return s.phase == RunPhase::kWarmup; }));
  const size_t sampling = first([](const auto& s) { return s.phase == RunPhase::kSampling; });
  picks.push_back(std::min(saved.size() - 1, sampling + 2));
  picks.push_back(saved.size() - 1);
  EXPECT_EQ(saved[picks[0]].phase, RunPhase::kSettling);
  EXPECT_EQ(saved[picks[1]].phase, RunPhase::kWarmup);
  EXPECT_EQ(saved[picks[2]].phase, RunPhase::kSampling);
  EXPECT_EQ(saved.back().step, straight->steps);  // the last one: the window complete
  for (size_t k : picks) {
    ASSERT_LT(k, saved.size());
    StatusOr<std::unique_ptr<CheckpointReader>> reader = CheckpointReader::Open(saved[k].path);
    ASSERT_TRUE(reader.ok()) << reader.status().message();
    EXPECT_EQ((*reader)->header().step, saved[k].step);
    StatusOr<RunOutput> resumed = RunSimulation(config, &quiet, reader->get());
    ASSERT_TRUE(resumed.ok()) << resumed.status().message();
    ExpectSameResult(*straight, *resumed,
                     "resumed at step " + std::to_string(saved[k].step) + " (phase " +
                         std::to_string(static_cast<int>(saved[k].phase)) + ")");
  }
}

TEST(CheckpointTest, SmoothOneThreadResumesBitForBit) {
  ASSERT_NO_FATAL_FAILURE(ResumeFromEveryKind(SmallScene(0.006, 0.15, 0.0, 1), 5));
}

TEST(CheckpointTest, RoughTwoThreadsResumesBitForBit) {
  // About 4,800 particles: two threads (one per 2,000 particles), the rough wall's histories.
  ASSERT_NO_FATAL_FAILURE(ResumeFromEveryKind(SmallScene(0.0035, 0.12, 0.002, 2), 9));
}

TEST(CheckpointTest, RefusesACheckpointOfAnotherJob) {
  testing::TempDir dir;
  const SimConfig a = SmallScene(0.006, 0.15, 0.0, 1);
  SavingObserver saving(dir.path().string(), 3);
  ASSERT_TRUE(RunSimulation(a, &saving).ok());
  SimConfig b = a;
  b.fill = 0.2;  // another particle count
  auto reader = CheckpointReader::Open(saving.saved().front().path);
  ASSERT_TRUE(reader.ok());
  NullObserver quiet;
  StatusOr<RunOutput> r = RunSimulation(b, &quiet, reader->get());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("bed_particles"), std::string::npos) << r.status().message();
}

TEST(CheckpointTest, DamagedFilesAreRefusedWithTheirPath) {
  testing::TempDir dir;
  EXPECT_EQ(CheckpointReader::Open(dir / "none.h5").status().code(), StatusCode::kNotFound);
  {
    std::ofstream junk(dir / "junk.h5");
    junk << "not hdf5";
  }
  auto junk = CheckpointReader::Open(dir / "junk.h5");
  ASSERT_FALSE(junk.ok());
  EXPECT_NE(junk.status().message().find("junk.h5"), std::string::npos);
  // A real checkpoint cut in half.
  SavingObserver saving(dir.path().string(), 3);
  ASSERT_TRUE(RunSimulation(SmallScene(0.006, 0.15, 0.0, 1), &saving).ok());
  const std::string path = saving.saved().back().path;
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  auto cut = CheckpointReader::Open(path);
  if (cut.ok()) {  // HDF5 may still open the superblock: then restoring must fail
    NullObserver quiet;
    StatusOr<RunOutput> r = RunSimulation(SmallScene(0.006, 0.15, 0.0, 1), &quiet, cut->get());
    EXPECT_FALSE(r.ok());
  }
}

}  // namespace
}  // namespace dem
