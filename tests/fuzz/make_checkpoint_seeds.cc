// Writes the seed corpus of checkpoint_fuzz: real checkpoints of the two fuzz jobs
// (tests/fuzz/fuzz_jobs.h), saved as demd saves them (JobCheckpointer), at a guard check while
// settling, at the start of the warm-up and of the sampling, at a guard check while sampling and at
// the end of the sampling. Usage: make_checkpoint_seeds DIR (files DIR/<job>-<n>-<phase>).
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "core/run/run_simulation.h"
#include "server/job_checkpointer.h"
#include "tests/fuzz/fuzz_jobs.h"

namespace dem::fuzz {
namespace {

class SeedObserver : public RunObserver {
 public:
  SeedObserver(std::string prefix, const FuzzJob& job) : prefix_(std::move(prefix)), job_(job) {}
  void OnProgress(const RunProgress& p) override { phase_ = p.phase; }
  // The first guard check of the settling and of the sampling.
  bool CheckpointDue() override {
    if (phase_ == RunPhase::kSettling && !settling_saved_) return settling_saved_ = true;
    if (phase_ == RunPhase::kSampling && !sampling_saved_) return sampling_saved_ = true;
    return false;
  }
  void OnCheckpoint(RunState& state) override {
    static const char* kPhase[] = {"", "settling", "warmup", "sampling"};
    const std::string path =
        prefix_ + "-" + std::to_string(saved_++) + "-" + kPhase[static_cast<int>(state.phase())];
    JobCheckpointer checkpointer(path, 1e9, "fuzz", job_.spec, job_.config);
    checkpointer.Save(state);
    if (checkpointer.saves() != 1) std::fprintf(stderr, "cannot write %s\n", path.c_str());
  }

 private:
  std::string prefix_;
  const FuzzJob& job_;
  RunPhase phase_ = RunPhase::kSettling;
  bool settling_saved_ = false, sampling_saved_ = false;
  int saved_ = 0;
};

}  // namespace
}  // namespace dem::fuzz

int main(int argc, char** argv) {
  using namespace dem::fuzz;
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_checkpoint_seeds DIR\n");
    return 2;
  }
  spdlog::set_level(spdlog::level::warn);
  std::filesystem::create_directories(argv[1]);
  for (auto [name, json] : {std::pair{"smooth", kSmoothJob}, std::pair{"rough", kRoughJob}}) {
    dem::StatusOr<FuzzJob> job = MakeJob(json);
    if (!job.ok()) {
      std::fprintf(stderr, "%s: %s\n", name, job.status().message().c_str());
      return 1;
    }
    SeedObserver observer(std::string(argv[1]) + "/" + name, *job);
    dem::StatusOr<dem::RunOutput> out = dem::RunSimulation(job->config, &observer);
    if (!out.ok()) {
      std::fprintf(stderr, "%s: %s\n", name, out.status().message().c_str());
      return 1;
    }
  }
  return 0;
}
