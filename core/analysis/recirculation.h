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
// The estimate (Recirculation::time_s, /summary recirculation_time_s): the renewal estimate from
// the entry rate,
//
//   T = N W / E,
//
// N the bed particles, E the entries into the layer counted in a window of length W. In steady
// state every particle enters once per trip, so the bed's entry rate is N / T with T the mean time
// between successive entries over all trips (each trip counted once). The expected number of
// entries in any interval of a stationary process is that rate times the interval's length, so E /
// W is unbiased whatever W, whether W is shorter or longer than a trip: every entry counts, no trip
// is cut off, nothing is censored. (Its ratio N W / E has a relative bias of order Var E / E^2,
// about 1e-4 for E ~ 1e4.) It needs steady flow over the window (the warm-up's job) and an entry
// rule that does not depend on the window's start: the rule looks back min_bed_fraction of a
// revolution (the dip test) and a particle's state at the first observation is a guess (one
// between the thresholds is taken as in the bed), so the first min_bed_fraction of a revolution of
// the window only establishes each particle's state: E counts the entries after it and W starts at
// the first observation at least that long after the window opened (W = last observation - that
// one). Entries are seen at the observations; an entry counted at t happened since the previous
// observation, so W is exact to the sampling interval at both ends.
//
// Why not a survival (Kaplan-Meier) mean of the trips, completed ones and those cut off by the
// window's end: its curve ends at the longest follow-up, shorter than W, so with trips longer than
// the window (a 0.5 revolution window against trips of about half a revolution) the tail and with
// it the mean are not identified; and the time from the window's start to a particle's first entry
// is a forward recurrence time (its mean is E[X^2] / 2 E[X], not E[X]), not a censored trip. The
// entry rate needs neither.
//
// Noise floor (time_se_s): the standard error of T from the spread of the per-particle entry
// counts n_i (those E sums), particles taken as independent: SE(T) = T sqrt(N s_n^2) / E, s_n^2
// the sample variance of n_i (delta method on T = N W / E). What it leaves out: fluctuations of the
// whole flow shared by every particle (they make it an underestimate), and it counts a lasting
// spread of trip times between particles (the bed's centre against its wall) as noise (an
// overestimate). On bench-4mm the first leads: sub-windows of one run differ by about 3 of these
// standard errors, so compare seeds for the full floor (bench/RESULTS.md, issue 18).
//
// The former estimate, kept as complete_trips_time_s (/summary
// recirculation_time_complete_trips_s): the mean over particles of each particle's mean interval
// between successive entries counted from the first observation; particles with fewer than two
// entries do not count, so a window shorter than a trip gives NaN and a short window keeps only
// the quick trips (biased low: 1.04 s with a 0.5 revolution window, 2.22 s with 1.05 revolutions on
// bench-4mm smooth). Even for a long window it is another average: per particle, not per trip, so
// when particles keep different cycle times it is larger than T (an arithmetic against a harmonic
// mean of the particles' cycle times). A particle already in the layer at the first observation has
// no known entry time: it counts from its next entry.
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

// Written to /summary as recirculation_estimator: which estimate recirculation_time_s is.
inline constexpr const char* kRecirculationEstimator = "renewal: N W / E";

struct Recirculation {
  // Renewal estimate N W / E; NaN when no entry was counted (or the window is shorter than the
  // settling-in part).
  double time_s = 0.0 / 0.0;
  double time_se_s = 0.0 / 0.0;   // its standard error (see the header comment); NaN as time_s
  int64_t particles = 0;          // N: the bed particles observed
  int64_t entries = 0;            // E: entries counted in the window W
  int64_t particles_entered = 0;  // particles with at least one counted entry
  double window_s = 0.0;          // W, s: from the first counted observation to the last
  // The former estimate: mean over particles of each particle's mean interval between successive
  // entries from the first observation on; NaN when no particle entered twice.
  double complete_trips_time_s = 0.0 / 0.0;
  int64_t complete_trips_particles = 0;  // particles with at least one complete interval
  int64_t intervals = 0;                 // complete intervals over all particles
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
    ar.Field("first_observation_s", first_s_);
    ar.Field("count_from_s", count_from_s_);
    ar.Field("last_observation_s", last_s_);
    ar.Field("entries", entries_);
    ar.CheckCount("recirculation: observations", observations_);
    ar.CheckCounts("recirculation: intervals", intervals_);
    ar.CheckCounts("recirculation: entries", entries_);
    const size_t n = in_layer_.size();
    if (ar.loading() &&
        (last_entry_s_.size() != n || exit_s_.size() != n || interval_sum_s_.size() != n ||
         intervals_.size() != n || entries_.size() != n))
      ar.Fail("recirculation: arrays of different lengths");
  }

 private:
  double omega_;
  double enter2_, leave2_;  // squared thresholds, (m/s)^2
  double min_bed_s_;
  int64_t observations_ = 0;
  double first_s_ = 0.0 / 0.0;        // first observation
  double count_from_s_ = 0.0 / 0.0;   // start of W: NaN until min_bed_s_ after first_s_
  double last_s_ = 0.0 / 0.0;         // last observation
  std::vector<uint8_t> in_layer_;     // per particle id
  std::vector<double> last_entry_s_;  // NaN until the first entry seen
  std::vector<double> exit_s_;        // last exit from the layer; -inf if never seen in it
  std::vector<double> interval_sum_s_;
  std::vector<int32_t> intervals_;
  std::vector<int32_t> entries_;  // entries after count_from_s_ (the renewal count)
};

}  // namespace dem
