// Band deformation (an analyzer: reads the particles only; SPEC "Observables", the paper's figures
// drift1mm and shear30). The particles whose centre lies in x_min <= x <= x_max at the first sample
// of the window are tagged by Particles::id (arrays get permuted). The band is a slab perpendicular
// to the rotation axis x, so the rotation itself does not move it: only axial drift deforms it.
//
// At every sample the tagged particles with |y| <= slab_half_width (the cut face at y = 0, the
// front half of the bed removed) add their solid volume to the (x, z) cell of their centre, on the
// cells of the mean-field grid (MeanFieldAccumulator: same origin and edge h). Consecutive
// intervals of interval_s of simulated time are kept as snapshots, compacity = mean tagged solid
// volume per cell / (h x 2 slab_half_width x h), each with its mean sample time. Whole particles go
// to one cell, as in the mean fields: exact on average over the slab.
//
// The particles must be seen after a whole number of circulations so that what was in the static
// bed is back in the bed and what was in the layer back in the layer; the circulation time T (the
// measured recirculation time) is known only at the end, so the snapshots are kept (a few kB each)
// and Result(T) picks the one nearest tag_time + n T (ChooseBandSnapshot).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/analysis/observables.h"
#include "core/engine/archive.h"
#include "core/engine/particles.h"

namespace dem {

struct BandOptions {
  double x_min = -0.04, x_max = -0.03;  // m, tagging range of the particle centres
  double slab_half_width = 0.006;       // m, > 0
  int circulations = 2;                 // n, >= 1
  double interval_s = 0.1;              // averaging interval of one snapshot
  // Samples later than this after the tagging are not accumulated (and cost nothing): the caller
  // sets it beyond any plausible n T, which bounds the snapshots kept.
  double horizon_s = std::numeric_limits<double>::infinity();
  // Upper bound on the snapshot values kept (floats): with a finite horizon that would need more,
  // the interval is lengthened to fit, so a long window on a fine grid cannot exhaust memory.
  int64_t max_values = int64_t{1} << 24;
};

// Which snapshot shows `circulations` circulations: the one whose time is nearest tag + n T. If the
// window (up to `last_time_s`, the last sample) is shorter than n T, the largest whole n >= 1 that
// fits; if not even one fits, the last snapshot, with the fraction (its time - tag) / T. A T that
// is not positive and finite (no recirculation measured) gives the last snapshot and NaN
// circulations.
struct BandChoice {
  size_t index = 0;
  double circulations = std::numeric_limits<double>::quiet_NaN();
};
BandChoice ChooseBandSnapshot(const std::vector<double>& snapshot_times_s, double tag_time_s,
                              double last_time_s, double circulation_time_s, int circulations);

class BandTracker {
 public:
  // The grid of MeanFieldAccumulator(tumbler_radius, cell_edge), in x and z.
  BandTracker(double tumbler_radius, double cell_edge, const BandOptions& options);

  // One sample at simulated time t_s; the first one tags the band.
  void Observe(const Particles& p, double t_s);
  // The first snapshot and the one ChooseBandSnapshot picks for T = circulation_time_s; an
  // unfinished last interval counts as a snapshot. No sample seen: snapshots = 0, empty arrays.
  BandDeformation Result(double circulation_time_s) const;

  // The snapshot interval on a grid of `cells_per_axis`^2 (x, z) cells: options.interval_s, or
  // longer where the snapshots up to the horizon would hold more than options.max_values values.
  static double SnapshotInterval(int cells_per_axis, const BandOptions& options);

  int64_t tagged_particles() const { return tagged_count_; }
  double interval_s() const { return interval_s_; }
  // Mean sample time of each snapshot so far, the unfinished interval last.
  std::vector<double> SnapshotTimes() const;

  // The tags, the closed snapshots and the interval being accumulated, for checkpoints (the grid
  // and the interval come from the constructor's arguments).
  void Visit(Archive& ar);

 private:
  struct Snapshot {
    double time_s;
    std::vector<float> compacity;  // nz*nx, x fastest
  };
  void Tag(const Particles& p, double t_s);
  Snapshot Current() const;
  void CloseInterval();

  BandOptions options_;
  double h_;
  int half_, n_;
  double interval_s_;
  bool tagged_ = false;
  double tag_time_s_ = std::numeric_limits<double>::quiet_NaN();
  double last_time_s_ = std::numeric_limits<double>::quiet_NaN();
  int64_t tagged_count_ = 0;
  std::vector<uint8_t> tag_;  // per particle id
  std::vector<Snapshot> snapshots_;
  // The interval being accumulated.
  int64_t current_index_ = -1;
  int64_t current_samples_ = 0;
  double current_time_sum_ = 0.0;
  std::vector<double> volume_;  // nz*nx, m^3 summed over samples
};

}  // namespace dem
