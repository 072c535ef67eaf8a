// Time-averaged fields on a cubic grid: the product of MeanFieldAccumulator, the input of the
// field analysis (core/analysis/field_analysis.h), stored under /fields; and the running frame
// streamed during sampling. Plain data, so that the run output (core/run/run_simulation.h), the
// analysis and the server can share them.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace dem {

// Cells each side of the central one of the grid of edge `cell` covering a sphere of `radius`: an
// odd count per axis, one cell centred at the origin (MeanFieldAccumulator; BandTracker uses the
// same cells in x and z).
inline int GridHalfCells(double radius, double cell) {
  return static_cast<int>(std::ceil(radius / cell - 0.5));
}

// Time-averaged fields on a cubic grid (row-major, x fastest: index = (iz * ny + iy) * nx + ix).
struct MeanFields {
  int nx = 0, ny = 0, nz = 0;
  double origin[3] = {0, 0, 0};  // centre of cell (0,0,0), m
  double spacing = 0.0;          // m
  double window_start_s = 0.0, window_end_s = 0.0;
  std::vector<double> velocity;   // nz*ny*nx*3, m/s, mass-weighted
  std::vector<double> compacity;  // nz*ny*nx, solid volume fraction
  std::vector<int64_t> samples;   // nz*ny*nx, particle-snapshot contributions
  std::vector<uint8_t> valid;     // nz*ny*nx, 1 if the cell is fully inside the sphere
};

// Running values during sampling: the x = 0 slice of the fields so far and the bulk observables
// computed on them (MeanFieldAccumulator::Frame; streamed as dem.v1.MeanFieldFrame).
struct FieldFrame {
  double window_start_s = 0.0, window_end_s = 0.0;
  int64_t samples = 0;
  double angle_of_repose_deg = 0.0 / 0.0;
  double flowing_layer_thickness_m = 0.0 / 0.0;
  double surface_speed_m_s = 0.0 / 0.0;
  int slice_ny = 0, slice_nz = 0;
  double slice_cell = 0.0;
  std::vector<float> slice_compacity, slice_vy, slice_vz;  // ny x nz, z fastest
};

}  // namespace dem
