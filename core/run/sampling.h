// The analyzers of the sampling window, each built only when the job's outputs ask for it: mean
// fields (with the streamed frames), recirculation entries, the band, the near-wall snapshots for
// the particle slip, and the mean kinetic energy. They read the World, never change it.
#pragma once

#include <cstdint>
#include <optional>

#include "core/analysis/band_tracker.h"
#include "core/analysis/mean_field_accumulator.h"
#include "core/analysis/observables.h"
#include "core/analysis/recirculation.h"
#include "core/engine/world.h"
#include "core/run/run_simulation.h"
#include "core/scene/sim_config.h"

namespace dem {

// Near-wall captures spread over the window, for the particle slip estimate.
constexpr int64_t kNearWallSnapshots = 64;

// The band tracker's options for a job: its tagging range, slab and circulations, and the snapshot
// interval and horizon that bound its memory.
BandOptions BandOptionsOf(const SimConfig& config);

class SamplingAnalyzers {
 public:
  // `sample_steps`: the window's length in steps; `window_start`: its start, s.
  SamplingAnalyzers(const SimConfig& config, int64_t sample_steps, double window_start);

  // After `steps` more steps of the window (every dt_fraction-th one is observed: once per tc);
  // returns how many steps may run before the next observation (StepDriver::Advance runs them in
  // one World::Run). `steps` never passes an observation.
  int64_t OnSteps(const World& world, int64_t steps);
  // After every guard check: the kinetic energy, near-wall snapshots, a frame when one is due.
  void OnCheck(const World& world, double kinetic_energy, RunObserver* observer);
  // A last frame at the window's end, whose values are the final observables.
  void EmitLastFrame(const World& world, RunObserver* observer);
  // /fields, /summary observables, /trajectories, /topography, /profiles, recirculation, /band.
  void Collect(const World& world, RunOutput* out) const;

  double window_start() const { return window_start_; }
  // Every analyzer's sums and the counters, for checkpoints.
  void Visit(Archive& ar);

  // Mean of the kinetic energy at the guard checks of the window; `fallback` if there was none.
  double MeanKineticEnergy(double fallback) const {
    return ke_count_ > 0 ? ke_sum_ / static_cast<double>(ke_count_) : fallback;
  }

 private:
  const SimConfig& config_;
  std::optional<MeanFieldAccumulator> fields_;
  std::optional<RecirculationTracker> recirculation_;
  std::optional<BandTracker> band_;
  std::optional<NearWallSnapshots> near_wall_;
  int64_t near_wall_every_ = 1;
  int64_t check_index_ = 0;
  int64_t sample_every_ = 1;
  int64_t sample_steps_ = 0;  // the window's length, which bounds the counters of a checkpoint
  int64_t sampled_ = 0;
  double window_start_ = 0.0;
  double next_frame_ = 0.0;
  double last_frame_end_ = 0.0;
  double ke_sum_ = 0.0;
  int64_t ke_count_ = 0;
};

}  // namespace dem
