// The bookkeeping of one job's time stepping, shared by every phase of the run protocol: steps the
// World in guard intervals (kGuardInterval steps), and at each interval runs the stability guards,
// polls the stop request, tracks the run's extremes and reports progress about once a second.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>

#include "common/status.h"
#include "core/engine/world.h"
#include "core/run/run_simulation.h"
#include "core/run/stability_guard.h"
#include "core/scene/sim_config.h"

namespace dem {

constexpr int kGuardInterval = 200;  // steps between guard checks, stop polls, progress
// The most steps run in one World::Run (each but the last drifts the next inside its force
// loop): a drain request waits at most this long.
constexpr int64_t kMaxRunSteps = 16;
// What `each_steps` returns when nothing of the phase reads the World between guard checks.
constexpr int64_t kNoObservation = kGuardInterval;

using Clock = std::chrono::steady_clock;

inline double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

class StepDriver {
 public:
  StepDriver(const SimConfig& config, RunObserver* observer, World* world,
             const StabilityGuard* guard)
      : config_(config),
        observer_(observer),
        world_(world),
        guard_(guard),
        start_(Clock::now()),
        last_report_(start_) {}

  // Runs up to `max_steps` steps of `phase`, calling `each_steps(n)` after every n steps (and once
  // with n = 0 before the first): it returns how many steps may run before it next reads the World
  // (>= 1), and the steps up to there run in one World::Run, up to kMaxRunSteps.
  // `each_check(kinetic_energy)` runs after every guard check; stops early when
  // `done(kinetic_energy)` returns true at a check. After each check (the only moments a job can be
  // saved and resumed exactly) a due checkpoint is taken, then the stop request polled. A phase
  // that a resumed job was saved in continues from the saved step. Errors: kAborted from a guard,
  // kCancelled on a stop request.
  template <class EachSteps, class EachCheck, class Done>
  Status Advance(RunPhase phase, int64_t max_steps, EachSteps&& each_steps, EachCheck&& each_check,
                 Done&& done) {
    int64_t taken = phase == phase_ ? taken_ : 0;
    int64_t first = phase == phase_ ? chunk_done_ : 0;  // a chunk cut by a drain goes on
    phase_ = phase;
    taken_ = taken;
    Report(true);
    int64_t free_steps = each_steps(int64_t{0});
    while (taken < max_steps) {
      const int64_t chunk = std::min<int64_t>(kGuardInterval, max_steps - taken);
      for (int64_t s = first; s < chunk;) {
        const int64_t run = std::min({chunk - s, free_steps, kMaxRunSteps});
        world_->Run(run);
        s += run;
        free_steps = each_steps(run);
        if (observer_ != nullptr && observer_->DrainRequested()) return Drain(s);
      }
      first = 0;
      chunk_done_ = 0;
      taken += chunk;
      if (Status s = CheckInterval(); !s.ok()) return s;
      each_check(kinetic_energy_);
      Report(false);
      if (done(kinetic_energy_)) break;
      taken_ = taken;
      if (observer_ != nullptr && observer_->CheckpointDue() && checkpoint_) checkpoint_();
      if (Status s = PollStop(); !s.ok()) return s;
    }
    return Status::Ok();
  }

  // Called when a checkpoint is due (the run protocol saves its whole state there).
  void set_checkpoint(std::function<void()> checkpoint) { checkpoint_ = std::move(checkpoint); }
  // Enters `phase` at its start (the phases call Advance once each, so a new phase starts at 0).
  void BeginPhase(RunPhase phase) {
    phase_ = phase;
    taken_ = 0;
    chunk_done_ = 0;
  }
  RunPhase phase() const { return phase_; }
  int64_t phase_steps() const { return taken_; }
  int64_t chunk_steps() const { return chunk_done_; }
  // The counters, extremes and the position in the current phase, for checkpoints. After a
  // restore the progress rate counts from the restored step.
  void Visit(Archive& ar);

  // A last report when the run is complete (step == total_steps).
  void Finish();

  void set_total_steps(int64_t total) { total_steps_ = total; }
  void set_rotation_start(double t) { rotation_start_ = t; }
  double max_overlap() const { return max_overlap_; }
  double max_centre_radius() const { return max_centre_radius_; }
  double max_rotating_energy() const { return max_rotating_energy_; }
  double elapsed() const { return Seconds(start_, Clock::now()); }

 private:
  // The end of a guard interval: overlaps, kinetic energy, guards, extremes.
  Status CheckInterval();
  Status PollStop() const;
  // Saves the state `steps` into the current chunk and stops with kCancelled.
  Status Drain(int64_t steps);
  void Report(bool force);

  const SimConfig& config_;
  RunObserver* observer_;
  World* world_;
  const StabilityGuard* guard_;
  Clock::time_point start_, last_report_;
  int64_t last_report_step_ = 0;
  int64_t total_steps_ = 0;
  RunPhase phase_ = RunPhase::kSettling;
  int64_t taken_ = 0;       // steps of phase_ done, at the last guard check
  int64_t chunk_done_ = 0;  // steps past it, when a drain cut the chunk
  std::function<void()> checkpoint_;
  double rotation_start_ = 0.0;
  double kinetic_energy_ = 0.0;
  double interval_overlap_ = 0.0;
  double max_overlap_ = 0.0;
  double max_centre_radius_ = 0.0;    // m, over the guard checks
  double max_rotating_energy_ = 0.0;  // J, over the guard checks once rotating
};

}  // namespace dem
