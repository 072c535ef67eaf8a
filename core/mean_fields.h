// Time-averaged fields on a cubic grid: the product of MeanFieldAccumulator, the input of the
// field analysis (core/field_analysis.h), stored under /fields. Its own header so that both the run
// output (core/run.h) and the analysis can use it without including each other.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace dem {

// Cells each side of the central one of the grid of edge `cell` covering a sphere of `radius`: an
// odd count per axis, one cell centred at the origin (MeanFieldAccumulator; BandTracker uses the same
// cells in x and z).
inline int GridHalfCells(double radius, double cell) {
  return static_cast<int>(std::ceil(radius / cell - 0.5));
}

// Time-averaged fields on a cubic grid (row-major, x fastest: index = (iz * ny + iy) * nx + ix).
struct MeanFields {
  int nx = 0, ny = 0, nz = 0;
  double origin[3] = {0, 0, 0};   // centre of cell (0,0,0), m
  double spacing = 0.0;           // m
  double window_start_s = 0.0, window_end_s = 0.0;
  std::vector<double> velocity;   // nz*ny*nx*3, m/s, mass-weighted
  std::vector<double> compacity;  // nz*ny*nx, solid volume fraction
  std::vector<int64_t> samples;   // nz*ny*nx, particle-snapshot contributions
  std::vector<uint8_t> valid;     // nz*ny*nx, 1 if the cell is fully inside the sphere
};

}  // namespace dem
