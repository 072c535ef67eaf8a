// Time-averaged fields on a cubic grid covering the tumbler (an analyzer: reads the particles only).
// Each snapshot assigns every particle wholly to the cell of its centre: the mass-weighted mean
// velocity is sum(m v) / sum(m) over all snapshots, the compacity sum(V_p) / (snapshots x cell
// volume). Assigning whole particles to one cell is exact on average for cells much larger than a
// particle and noisy for cells near d; the default cell edge 2 d is the paper's compromise. Only
// cells whose eight corners are inside the sphere are marked valid (SPEC "Observables").
//
// The grid has an odd number of cells per axis with one centred at the origin, so that the x = 0
// slice (the equator) is a row of cells rather than a boundary between two.
#pragma once

#include <cstdint>
#include <vector>

#include "core/particles.h"
#include "core/run.h"

namespace dem {

class MeanFieldAccumulator {
 public:
  MeanFieldAccumulator(double tumbler_radius, double cell_edge);

  void Accumulate(const Particles& p);
  int64_t snapshots() const { return snapshots_; }

  MeanFields Result(double window_start_s, double window_end_s) const;
  // The x = 0 slice of the current averages, with the angle of repose and surface speed derived
  // from it (see FreeSurfaceFromSlice).
  FieldFrame Frame(double window_start_s, double window_end_s) const;

  int n() const { return n_; }
  double cell() const { return h_; }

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

// Free surface of an x = 0 slice (ny x nz, z fastest, cell edge h, cell (0,0) centred at
// (origin, origin)): in each column, the upper crossing of compacity 0.3, linearly interpolated; the
// dynamic angle of repose is the slope of a least-squares line through the crossings with
// |y| <= R / 2 (positive when the surface is higher at y > 0), in degrees; the surface speed is the
// mean in-plane speed of the cells just below the surface in those columns. NaN when fewer than
// three columns have a surface.
struct FreeSurface {
  double angle_of_repose_deg;
  double surface_speed_m_s;
};
FreeSurface FreeSurfaceFromSlice(const std::vector<float>& compacity, const std::vector<float>& vy,
                                 const std::vector<float>& vz, int ny, int nz, double origin,
                                 double h, double tumbler_radius);

}  // namespace dem
