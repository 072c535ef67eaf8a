#include "core/run/sampling.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <utility>

#include "core/run/step_driver.h"

namespace dem {
namespace {

// Band snapshots are kept up to this many revolutions per requested circulation: a circulation (a
// ride up with the bed, less than a turn, then a quick run down the surface) takes about half a
// revolution (2.1 s at 15 rpm, period 4 s, in the paper), so this is ample and bounds the memory.
constexpr double kBandRevolutionsPerCirculation = 2.0;
constexpr double kBandInterval = 0.1;  // s of simulated time per band snapshot

}  // namespace

BandOptions BandOptionsOf(const SimConfig& config) {
  const OutputConfig& o = config.outputs;
  BandOptions bo;
  bo.x_min = o.band_x_min;
  bo.x_max = o.band_x_max;
  bo.slab_half_width = o.band_slab_half_width > 0.0 ? o.band_slab_half_width : 1.5 * config.d;
  bo.circulations = o.band_circulations;
  bo.interval_s = kBandInterval;
  const double period = 2.0 * kPi / config.omega();
  bo.horizon_s = bo.circulations * kBandRevolutionsPerCirculation * period;
  return bo;
}

SamplingAnalyzers::SamplingAnalyzers(const SimConfig& config, int64_t sample_steps,
                                     double window_start)
    : config_(config), sample_steps_(sample_steps), window_start_(window_start) {
  const OutputConfig& o = config.outputs;
  const double grid_cell = o.grid_cell > 0.0 ? o.grid_cell : 2.0 * config.d;
  if (o.mean_fields) fields_.emplace(config.tumbler_radius, grid_cell);
  if (o.recirculation) recirculation_.emplace(config.omega(), config.tumbler_radius);
  // The band is timed by the measured recirculation time, so it runs only with it.
  if (o.band && o.recirculation)
    band_.emplace(config.tumbler_radius, grid_cell, BandOptionsOf(config));
  // The particle slip needs the free surface, known only at the end: keep the wall shell of the
  // bed at about kNearWallSnapshots guard checks spread over the window.
  if (o.mean_fields && o.wall_profiles) near_wall_.emplace(config.tumbler_radius);
  const int64_t checks = std::max<int64_t>(1, sample_steps / kGuardInterval);
  near_wall_every_ = (checks + kNearWallSnapshots - 1) / kNearWallSnapshots;
  sample_every_ = std::max<int64_t>(1, std::llround(config.dt_fraction));
  next_frame_ = window_start + o.frame_interval;
  last_frame_end_ = window_start;
}

int64_t SamplingAnalyzers::OnSteps(const World& world, int64_t steps) {
  const int64_t due = sample_every_ - sampled_ % sample_every_;
  assert(steps <= due);
  sampled_ += steps;
  if (steps == due) {
    if (fields_) fields_->Accumulate(world.particles());
    if (recirculation_) recirculation_->Observe(world.particles(), world.time());
    if (band_) band_->Observe(world.particles(), world.time());
  }
  return sample_every_ - sampled_ % sample_every_;
}

void SamplingAnalyzers::OnCheck(const World& world, double kinetic_energy, RunObserver* observer) {
  ke_sum_ += kinetic_energy;
  ++ke_count_;
  if (near_wall_ && check_index_++ % near_wall_every_ == 0) near_wall_->Capture(world.particles());
  const double interval = config_.outputs.frame_interval;
  if (fields_ && observer != nullptr && interval > 0.0 && world.time() >= next_frame_) {
    observer->OnFrame(fields_->Frame(window_start_, world.time()));
    last_frame_end_ = world.time();
    next_frame_ += interval;
  }
}

void SamplingAnalyzers::EmitLastFrame(const World& world, RunObserver* observer) {
  if (fields_ && observer != nullptr && config_.outputs.frame_interval > 0.0 &&
      world.time() > last_frame_end_)
    observer->OnFrame(fields_->Frame(window_start_, world.time()));
}

void SamplingAnalyzers::Collect(const World& world, RunOutput* out) const {
  if (fields_) {
    out->fields = fields_->Result(window_start_, world.time());
    out->observables =
        ComputeObservables(out->fields, config_, near_wall_ ? &*near_wall_ : nullptr);
  }
  if (recirculation_) {
    out->observables.recirculation_computed = true;
    out->observables.recirculation = recirculation_->Result();
  }
  if (band_) {
    BandDeformation b = band_->Result(out->observables.recirculation_time_s());
    out->observables.band_computed = b.snapshots > 0;
    out->observables.band = std::move(b);
  }
}

void SamplingAnalyzers::Visit(Archive& ar) {
  ar.Field("check_index", check_index_);
  ar.Field("sampled", sampled_);
  ar.Field("next_frame_s", next_frame_);
  ar.Field("last_frame_end_s", last_frame_end_);
  ar.Field("kinetic_energy_sum_J", ke_sum_);
  ar.Field("kinetic_energy_count", ke_count_);
  // Each counts steps or guard checks of the window, so none passes its length (a damaged
  // checkpoint's would overflow as the window goes on).
  const auto in_window = [&](int64_t v) { return v >= 0 && v <= sample_steps_ + 1; };
  if (ar.loading() && !(in_window(sampled_) && in_window(check_index_) && in_window(ke_count_))) {
    ar.Fail("sampling counters out of range (sampled " + std::to_string(sampled_) +
            ", check_index " + std::to_string(check_index_) + ", kinetic_energy_count " +
            std::to_string(ke_count_) + "; the window has " + std::to_string(sample_steps_) +
            " steps)");
    return;
  }
  if (fields_) {
    ArchiveGroup g(ar, "mean_fields");
    fields_->Visit(ar);
  }
  if (recirculation_) {
    ArchiveGroup g(ar, "recirculation");
    recirculation_->Visit(ar);
  }
  if (band_) {
    ArchiveGroup g(ar, "band");
    band_->Visit(ar);
  }
  if (near_wall_) {
    ArchiveGroup g(ar, "near_wall");
    near_wall_->Visit(ar);
  }
}

}  // namespace dem
