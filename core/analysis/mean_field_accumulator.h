// Time-averaged fields on a cubic grid covering the tumbler (an analyzer: reads the particles
// only). Each snapshot assigns every particle wholly to the cell of its centre: the mass-weighted
// mean velocity is sum(m v) / sum(m) over all snapshots, the compacity sum(V_p) / (snapshots x cell
// volume). Assigning whole particles to one cell is exact on average for cells much larger than a
// particle and noisy for cells near d; the default cell edge 2 d is the paper's compromise. Only
// cells whose eight corners are inside the sphere are marked valid (SPEC "Observables").
//
// The grid has an odd number of cells per axis with one centred at the origin, so that the x = 0
// slice (the equator) is a row of cells rather than a boundary between two.
#pragma once

#include <cstdint>
#include <vector>

#include "core/analysis/mean_fields.h"
#include "core/engine/archive.h"
#include "core/engine/particles.h"

namespace dem {

class MeanFieldAccumulator {
 public:
  MeanFieldAccumulator(double tumbler_radius, double cell_edge);

  void Accumulate(const Particles& p);
  int64_t snapshots() const { return snapshots_; }

  MeanFields Result(double window_start_s, double window_end_s) const;
  // The x = 0 slice of the current averages, with the angle of repose, the centre flowing-layer
  // thickness and the surface speed computed by ComputeBulkObservables on the running fields, as
  // the final observables are (a frame at the window's end shows the final values). Builds the
  // whole field, O(cells): cheap next to the steps between frames.
  FieldFrame Frame(double window_start_s, double window_end_s) const;
  // Cells per axis of a frame's slice at most (finer grids are merged in blocks).
  static constexpr int kMaxSliceCells = 128;

  int n() const { return n_; }
  double cell() const { return h_; }

  // The sums so far, for checkpoints (the grid comes from the constructor's arguments).
  void Visit(Archive& ar) {
    ar.Field("snapshots", snapshots_);
    ar.Field("mass", mass_);
    ar.Field("momentum", momentum_);
    ar.Field("volume", volume_);
    ar.Field("count", count_);
    ar.CheckCount("mean_fields: snapshots", snapshots_);
    ar.CheckCounts("mean_fields: count", count_);
    const size_t cells = static_cast<size_t>(n_) * n_ * n_;
    if (ar.loading() && (mass_.size() != cells || momentum_.size() != 3 * cells ||
                         volume_.size() != cells || count_.size() != cells))
      ar.Fail("mean_fields: grid size differs from the job's");
  }

 private:
  size_t Index(int ix, int iy, int iz) const {
    return (static_cast<size_t>(iz) * n_ + iy) * n_ + ix;
  }
  double radius_;
  double h_;
  int half_;  // cells each side of the central one
  int n_;
  int64_t snapshots_ = 0;
  std::vector<double> mass_, momentum_, volume_;  // momentum_ 3 per cell
  std::vector<int64_t> count_;
};

}  // namespace dem
