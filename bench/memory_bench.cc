// dem_memory_bench: a job's memory estimate (core/run/memory_estimate.h) against what the job
// really takes, for bench/memory_estimate.sh and bench/RESULTS.md (issue 15).
//
//   dem_memory_bench --spec job.json [--threads N] [--kept-frames K]
//       the SimConfig as demd builds it (SpecToConfig), the counts, the estimate term by term
//   dem_memory_bench --spec job.json --run out.h5 [--checkpoint out.ckpt]
//       also runs the job in this process through RunJobToFile (what `demd run` and demd's workers
//       call; with --checkpoint it saves at every phase change as they do, --keep-checkpoint 1
//       leaves the last one) and reports VmRSS just before the job (the baseline), VmHWM (the peak
//       resident set) after it, and per stage the largest resident set and live heap sampled
//
// Prints one JSON line. The particle limits are lifted, so that the estimate of a job demd would
// refuse can be printed too.
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include <google/protobuf/util/json_util.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "core/run/memory_estimate.h"
#include "server/job_checkpointer.h"
#include "server/job_runner.h"
#include "server/spec_validation.h"

namespace {

long ReadStatusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(key);
  while (std::getline(in, line)) {
    if (line.compare(0, n, key) == 0) return std::atol(line.c_str() + n + 1);
  }
  return -1;
}

// Where the job is, for the resident-set samples: the run phases 1-3, then a checkpoint being
// saved, the end of sampling (observables) and the result file being written.
enum Stage { kSettling = 1, kWarmup, kSampling, kCheckpoint, kFinish, kWriting, kStages };
const char* const kStageNames[kStages] = {"",           "settling", "warmup", "sampling",
                                          "checkpoint", "finish",   "writing"};

// Frames computed as demd computes them (an observer is present) but kept by no one; phase
// changes checkpointed when asked.
class QuietObserver : public dem::RunObserver {
 public:
  QuietObserver(dem::JobCheckpointer* checkpointer, std::atomic<int>* stage)
      : checkpointer_(checkpointer), stage_(stage) {}
  void OnProgress(const dem::RunProgress& p) override {
    stage_->store(p.step >= p.total_steps ? kFinish : static_cast<int>(p.phase));
  }
  void OnFrame(const dem::FieldFrame&) override { ++frames_; }
  void OnCheckpoint(dem::RunState& state) override {
    if (checkpointer_ == nullptr) return;
    const int was = stage_->exchange(kCheckpoint);
    checkpointer_->Save(state);
    stage_->store(was);
  }
  int frames() const { return frames_; }

 private:
  dem::JobCheckpointer* checkpointer_;
  std::atomic<int>* stage_;
  int frames_ = 0;
};

// The largest resident set seen in each stage, sampled every 2 ms from /proc/self/statm (short
// peaks can slip between samples; VmHWM has the true maximum).
class RssSampler {
 public:
  explicit RssSampler(const std::atomic<int>* stage) : stage_(stage), thread_([this] { Loop(); }) {}
  ~RssSampler() { Stop(); }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  long max_bytes(int stage) const { return max_[stage]; }
  // The most bytes malloc had handed out and not got back (all arenas), per stage: against the
  // resident set, what freed but still resident memory adds.
  long max_live_bytes(int stage) const { return live_[stage]; }

 private:
  void Loop() {
    const long page = sysconf(_SC_PAGESIZE);
    while (!stop_) {
      std::ifstream statm("/proc/self/statm");
      long size = 0, resident = 0;
      statm >> size >> resident;
      const int s = stage_->load();
      if (s > 0 && s < kStages) {
        max_[s] = std::max(max_[s], resident * page);
        const struct mallinfo2 m = mallinfo2();
        live_[s] = std::max(live_[s], static_cast<long>(m.uordblks + m.hblkhd));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  const std::atomic<int>* stage_;
  std::atomic<bool> stop_{false};
  long max_[kStages] = {};
  long live_[kStages] = {};
  std::thread thread_;
};

int Usage() {
  std::fprintf(stderr,
               "usage: dem_memory_bench --spec job.json [--threads N] [--kept-frames K] "
               "[--run out.h5 [--checkpoint out.ckpt [--keep-checkpoint 1]]]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string spec_path, out_path, checkpoint_path;
  int threads = 0;
  bool keep_checkpoint = false;  // the last one (end of sampling) shows the lists' real sizes
  long kept_frames = 0;          // what `demd run` keeps; demd's queue keeps up to 4096
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage();
    const char* v = argv[++i];
    if (a == "--spec") {
      spec_path = v;
    } else if (a == "--threads") {
      threads = std::atoi(v);
    } else if (a == "--kept-frames") {
      kept_frames = std::atol(v);
    } else if (a == "--run") {
      out_path = v;
    } else if (a == "--checkpoint") {
      checkpoint_path = v;
    } else if (a == "--keep-checkpoint") {
      keep_checkpoint = std::atoi(v) != 0;
    } else {
      return Usage();
    }
  }
  if (spec_path.empty()) return Usage();
  spdlog::set_default_logger(spdlog::stderr_color_mt("bench"));  // stdout holds the JSON only
  std::ifstream in(spec_path);
  std::stringstream text;
  text << in.rdbuf();
  dem::v1::JobSpec spec;
  if (!google::protobuf::util::JsonStringToMessage(text.str(), &spec).ok()) {
    std::fprintf(stderr, "dem_memory_bench: %s is not a JobSpec\n", spec_path.c_str());
    return 2;
  }
  if (threads > 0) spec.set_threads(threads);
  dem::ServerLimits limits;
  limits.hardware_threads = dem::HardwareThreads();
  limits.max_bed_particles = std::numeric_limits<int64_t>::max();
  limits.max_wall_particles = std::numeric_limits<int64_t>::max();
  dem::StatusOr<dem::SimConfig> config = dem::SpecToConfig(spec, limits);
  if (!config.ok()) {
    std::fprintf(stderr, "dem_memory_bench: %s\n", config.status().message().c_str());
    return 2;
  }
  const int64_t n = dem::BedParticleCount(*config);
  const int64_t w = dem::EstimatedWallParticleCount(*config);
  dem::MemoryEstimateOptions options;
  options.kept_frames = kept_frames;
  const dem::JobMemoryEstimate e = dem::EstimateJobMemory(*config, n, w, options);

  std::printf(
      "{\"spec\": \"%s\", \"bed_particles\": %lld, \"wall_particles_estimated\": %lld, "
      "\"threads\": %d, \"grid_cells\": %lld, \"listed_pairs\": %.0f, \"estimate_bytes\": %lld, "
      "\"terms\": {\"bed_particles\": %lld, \"wall_particles\": %lld, \"neighbor\": %lld, "
      "\"contact_history\": %lld, \"thread_buffers\": %lld, \"grid\": %lld, \"band\": %lld, "
      "\"recirculation\": %lld, \"near_wall\": %lld, \"frames\": %lld, \"transient\": %lld, "
      "\"allocator\": %lld, \"other\": %lld}, \"transient_what\": \"%s\", \"describe\": \"%s\"",
      spec_path.c_str(), static_cast<long long>(n), static_cast<long long>(w), e.threads,
      static_cast<long long>(e.grid_cells), e.listed_pairs, static_cast<long long>(e.total_bytes()),
      static_cast<long long>(e.bed_particles_bytes), static_cast<long long>(e.wall_particles_bytes),
      static_cast<long long>(e.neighbor_bytes), static_cast<long long>(e.contact_history_bytes),
      static_cast<long long>(e.thread_buffer_bytes), static_cast<long long>(e.grid_bytes),
      static_cast<long long>(e.band_bytes), static_cast<long long>(e.recirculation_bytes),
      static_cast<long long>(e.near_wall_bytes), static_cast<long long>(e.frames_bytes),
      static_cast<long long>(e.transient_bytes), static_cast<long long>(e.allocator_bytes),
      static_cast<long long>(e.other_bytes), e.transient_what, e.Describe().c_str());
  if (!out_path.empty()) {
    std::unique_ptr<dem::JobCheckpointer> checkpointer;
    if (!checkpoint_path.empty()) {
      std::remove(checkpoint_path.c_str());
      checkpointer =
          std::make_unique<dem::JobCheckpointer>(checkpoint_path, 1e9, "bench", spec, *config);
    }
    std::atomic<int> stage{kSettling};
    QuietObserver observer(checkpointer.get(), &stage);
    dem::RunJobOptions run;
    run.writing = [&] { stage.store(kWriting); };
    {
      std::ofstream clear("/proc/self/clear_refs");  // "5": VmHWM back to the current VmRSS
      clear << "5";
    }
    const long baseline_kb = ReadStatusKb("VmRSS:");
    const struct mallinfo2 m0 = mallinfo2();
    const long baseline_live = static_cast<long>(m0.uordblks + m0.hblkhd);
    RssSampler sampler(&stage);
    auto info = dem::RunJobToFile(spec, *config, out_path, &observer, run);
    const long peak_kb = ReadStatusKb("VmHWM:");
    sampler.Stop();
    if (checkpointer && !keep_checkpoint) checkpointer->Remove();
    if (!info.ok()) {
      std::printf("}\n");
      std::fprintf(stderr, "dem_memory_bench: job failed: %s\n", info.status().message().c_str());
      return 1;
    }
    const double growth = (static_cast<double>(peak_kb) - baseline_kb) * 1024.0;
    std::printf(
        ", \"wall_particles\": %lld, \"frames\": %d, \"baseline_rss_bytes\": %lld, "
        "\"peak_rss_bytes\": %lld, \"peak_minus_baseline_bytes\": %.0f, "
        "\"estimate_over_measured\": %.3f",
        static_cast<long long>(info->wall_particle_count), observer.frames(),
        static_cast<long long>(baseline_kb) * 1024, static_cast<long long>(peak_kb) * 1024, growth,
        growth > 0 ? static_cast<double>(e.total_bytes()) / growth : 0.0);
    std::printf(", \"stage_peak_minus_baseline_bytes\": {");
    for (int s = 1; s < kStages; ++s)
      std::printf("%s\"%s\": %ld", s > 1 ? ", " : "", kStageNames[s],
                  sampler.max_bytes(s) > 0 ? sampler.max_bytes(s) - baseline_kb * 1024 : 0);
    std::printf("}, \"stage_live_heap_bytes\": {");
    for (int s = 1; s < kStages; ++s)
      std::printf("%s\"%s\": %ld", s > 1 ? ", " : "", kStageNames[s], sampler.max_live_bytes(s));
    std::printf("}, \"baseline_live_heap_bytes\": %ld", baseline_live);
  }
  std::printf("}\n");
  return 0;
}
