// Recirculation time (an analyzer: reads the particles only): how long a particle takes from one
// entry into the flowing layer to the next, i.e. one trip down the surface and back up with the
// bed.
//
// A particle is in the flowing layer while it moves relative to solid-body rotation: with
// u = |v - omega x-hat x r| (solid body v = omega (0, -z, y)), it enters when u exceeds
// enter_fraction * omega R and leaves when u falls below leave_fraction * omega R. The bed rises
// with the wall at u ~ 0, the layer runs at several omega R; the hysteresis keeps a particle
// hovering near the lower boundary (where u ~ omega |z|, a fraction of omega R) from counting as
// many entries, and a return to the layer counts as a new entry only after min_bed_fraction of a
// revolution spent in the bed (collisional fluctuations in the layer can dip below the exit
// threshold for a moment; a real trip through the bed takes a good part of a revolution). The
// thresholds set where a trip starts, not its length, so the result depends on them only weakly.
//
// The recirculation time is the mean over particles of each particle's mean interval between
// successive entries within the sampling window; particles with fewer than two entries do not count
// (so a window shorter than a trip gives NaN, and a short window favours the quicker trips). A
// particle already in the layer at the first observation has no known entry time: it counts from
// its next entry.
#pragma once

#include <cstdint>
#include <vector>

#include "core/engine/archive.h"
#include "core/engine/particles.h"

namespace dem {

struct RecirculationOptions {
  double enter_fraction = 0.5;    // of the wall speed omega R
  double leave_fraction = 0.25;   // of omega R; below enter_fraction
  double min_bed_fraction = 0.1;  // of a revolution, 2 pi / omega
};

struct Recirculation {
  double time_s = 0.0 / 0.0;  // NaN when no particle entered twice
  int64_t particles = 0;      // particles with at least one complete interval
  int64_t intervals = 0;      // complete intervals over all particles
};

class RecirculationTracker {
 public:
  RecirculationTracker(double omega, double tumbler_radius, RecirculationOptions options = {});

  // One snapshot at simulated time t_s; particles are matched across snapshots by Particles::id.
  void Observe(const Particles& p, double t_s);
  Recirculation Result() const;
  int64_t observations() const { return observations_; }

  // Per-particle state so far, for checkpoints.
  void Visit(Archive& ar) {
    ar.Field("observations", observations_);
    ar.Field("in_layer", in_layer_);
    ar.Field("last_entry_s", last_entry_s_);
    ar.Field("exit_s", exit_s_);
    ar.Field("interval_sum_s", interval_sum_s_);
    ar.Field("intervals", intervals_);
    const size_t n = in_layer_.size();
    if (ar.loading() && (last_entry_s_.size() != n || exit_s_.size() != n ||
                         interval_sum_s_.size() != n || intervals_.size() != n))
      ar.Fail("recirculation: arrays of different lengths");
  }

 private:
  double omega_;
  double enter2_, leave2_;  // squared thresholds, (m/s)^2
  double min_bed_s_;
  int64_t observations_ = 0;
  std::vector<uint8_t> in_layer_;     // per particle id
  std::vector<double> last_entry_s_;  // NaN until the first entry seen
  std::vector<double> exit_s_;        // last exit from the layer; -inf if never seen in it
  std::vector<double> interval_sum_s_;
  std::vector<int32_t> intervals_;
};

}  // namespace dem
