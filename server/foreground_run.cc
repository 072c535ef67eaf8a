#include "server/foreground_run.h"

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include "server/job_checkpointer.h"
#include "server/job_runner.h"
#include "server/run_events.h"
#include "server/spec_validation.h"

namespace dem {
namespace {

std::atomic<int> g_stop_signal{0};

extern "C" void OnStopSignal(int sig) { g_stop_signal.store(sig); }

void InstallStopHandler() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}

// Logs progress once per engine report; saves checkpoints when asked to.
class ConsoleObserver : public RunObserver {
 public:
  ConsoleObserver(JobCheckpointer* checkpointer, EventFileWriter* events)
      : checkpointer_(checkpointer), events_(events) {}

  void OnProgress(const RunProgress& p) override {
    if (events_ != nullptr) {
      v1::JobEvent ev;
      *ev.mutable_progress() = last_ = ProgressToProto(p);
      events_->Write(ev);
    }
    static const char* kPhase[] = {"?", "settling", "warmup", "sampling"};
    spdlog::info(
        "{:9} step {}/{} t={:.4f}s rev={:.3f} {:.3g} particle-steps/s KE={:.3e} J overlap={:.4f}",
        kPhase[static_cast<int>(p.phase)], p.step, p.total_steps, p.simulated_time_s, p.revolutions,
        p.particle_steps_per_second, p.kinetic_energy_j, p.max_overlap_ratio);
  }
  void OnFrame(const FieldFrame& f) override {
    if (events_ != nullptr) {
      v1::JobEvent ev;
      *ev.mutable_frame() = FrameToProto(f);
      events_->Write(ev);
    }
    spdlog::info(
        "frame: window [{:.3f}, {:.3f}] s, {} samples, angle {:.2f} deg, flowing layer "
        "{:.4f} m, surface speed {:.3f} m/s",
        f.window_start_s, f.window_end_s, f.samples, f.angle_of_repose_deg,
        f.flowing_layer_thickness_m, f.surface_speed_m_s);
  }
  // A signal drains (saves, then stops) with --checkpoint, and only stops without it.
  bool StopRequested() override { return checkpointer_ == nullptr && g_stop_signal.load() != 0; }
  bool CheckpointDue() override { return checkpointer_ != nullptr && checkpointer_->Due(); }
  bool DrainRequested() override {
    return checkpointer_ != nullptr && g_stop_signal.load(std::memory_order_relaxed) != 0;
  }
  void OnCheckpoint(RunState& state) override {
    if (checkpointer_ == nullptr) return;
    checkpointer_->Save(state);
    if (g_stop_signal.load() != 0) saved_after_signal_ = checkpointer_->saves();
  }
  // Whether the last save came after the stop signal (the file then holds where the run stopped).
  bool SavedAfterSignal() const { return saved_after_signal_ > 0; }
  // The last progress with phase WRITING, for the events file.
  void Writing() {
    if (events_ == nullptr) return;
    v1::JobEvent ev;
    last_.set_phase(v1::PHASE_WRITING);
    *ev.mutable_progress() = last_;
    events_->Write(ev);
  }

 private:
  JobCheckpointer* checkpointer_;
  EventFileWriter* events_;
  v1::Progress last_;
  int64_t saved_after_signal_ = 0;
};

StatusOr<v1::JobSpec> ReadSpec(const std::string& path) {
  std::ifstream in(path);
  if (!in) return InvalidArgument("cannot read " + path);
  std::stringstream text;
  text << in.rdbuf();
  v1::JobSpec spec;
  auto parsed = google::protobuf::util::JsonStringToMessage(text.str(), &spec);
  if (!parsed.ok())
    return InvalidArgument(path + " is not a JobSpec in protobuf JSON: " + parsed.ToString());
  return spec;
}

}  // namespace

int RunForeground(const ForegroundOptions& o) {
  StatusOr<v1::JobSpec> spec = ReadSpec(o.spec_path);
  if (!spec.ok()) {
    std::fprintf(stderr, "demd run: %s\n", spec.status().message().c_str());
    return kRunUsage;
  }
  if (o.threads > 0) spec->set_threads(o.threads);
  ServerLimits limits;
  limits.hardware_threads = HardwareThreads();
  limits.max_bed_particles = o.max_particles;
  limits.max_wall_particles = o.max_wall_particles;
  limits.check_fidelity = !o.unchecked_fidelity;
  auto config = SpecToConfig(*spec, limits);
  if (!config.ok()) {
    std::fprintf(stderr, "demd run: invalid spec: %s\n", config.status().message().c_str());
    return kRunUsage;
  }
  if (o.unchecked_fidelity) config->min_steps_per_contact = 1.0;  // the runtime guards still watch

  std::unique_ptr<JobCheckpointer> checkpointer;
  std::unique_ptr<CheckpointReader> resume;
  if (!o.checkpoint_path.empty()) {
    checkpointer = std::make_unique<JobCheckpointer>(o.checkpoint_path, o.checkpoint_interval_s,
                                                     o.job_id, *spec, *config);
    resume = checkpointer->OpenForResume();
    if (!checkpointer->rejected().empty()) {
      std::fprintf(stderr,
                   "demd run: --checkpoint %s cannot resume this job: %s; remove it to start "
                   "over\n",
                   o.checkpoint_path.c_str(), checkpointer->rejected().c_str());
      return kRunUsage;
    }
    if (resume)
      spdlog::info("resuming {} from step {} (resume {})", o.checkpoint_path,
                   checkpointer->last_step(), checkpointer->resumes());
  }
  std::unique_ptr<EventFileWriter> events;
  if (!o.events_path.empty()) {
    auto opened = EventFileWriter::Open(o.events_path);
    if (!opened.ok()) {
      std::fprintf(stderr, "demd run: --events: %s\n", opened.status().message().c_str());
      return kRunUsage;
    }
    events = std::move(*opened);
  }
  InstallStopHandler();
  ConsoleObserver observer(checkpointer.get(), events.get());
  RunJobOptions run;
  run.writing = [&] { observer.Writing(); };
  run.job_id = o.job_id;
  run.resumes = checkpointer ? checkpointer->resumes() : 0;
  run.resume = resume.get();
  auto info = RunJobToFile(*spec, *config, o.out_path, &observer, run);
  resume.reset();
  if (!info.ok() && info.status().code() == StatusCode::kCancelled) {
    if (observer.SavedAfterSignal()) {
      std::fprintf(stderr,
                   "demd run: signal %d: checkpointed at step %lld in %s; run the same command "
                   "again to resume (exit %d)\n",
                   g_stop_signal.load(), static_cast<long long>(checkpointer->last_step()),
                   o.checkpoint_path.c_str(), kRunCheckpointed);
      return kRunCheckpointed;
    }
    std::fprintf(stderr, "demd run: stopped by signal %d; nothing saved (no --checkpoint)\n",
                 g_stop_signal.load());
    return kRunStopped;
  }
  if (!info.ok()) {
    std::fprintf(stderr, "demd run: job failed: %s\n", info.status().message().c_str());
    return kRunJobFailed;
  }
  if (checkpointer) checkpointer->Remove();
  std::printf("%s %lld bytes sha256 %s\n", o.out_path.c_str(),
              static_cast<long long>(info->size_bytes), info->sha256.c_str());
  return kRunOk;
}

}  // namespace dem
