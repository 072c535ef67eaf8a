// Synthetic mean-field grids shared by the analysis tests.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/analysis/mean_fields.h"

namespace dem::testing {

// A grid laid out like MeanFieldAccumulator's: odd, centred, valid = fully inside the sphere; every
// cell sampled unless `sample_outside` is false (then cells wholly outside the sphere are empty).
inline MeanFields CentredGrid(double R, double h, bool sample_outside = true) {
  MeanFields f;
  const int half = static_cast<int>(std::ceil(R / h - 0.5));
  f.nx = f.ny = f.nz = 2 * half + 1;
  for (double& o : f.origin) o = -half * h;
  f.spacing = h;
  const size_t cells = static_cast<size_t>(f.nx) * f.ny * f.nz;
  f.velocity.assign(3 * cells, 0.0);
  f.compacity.assign(cells, 0.0);
  f.samples.assign(cells, 1);
  f.valid.assign(cells, 0);
  for (int iz = 0; iz < f.nz; ++iz)
    for (int iy = 0; iy < f.ny; ++iy)
      for (int ix = 0; ix < f.nx; ++ix) {
        const size_t k = (static_cast<size_t>(iz) * f.ny + iy) * f.nx + ix;
        const double fx = (std::abs(ix - half) + 0.5) * h, fy = (std::abs(iy - half) + 0.5) * h,
                     fz = (std::abs(iz - half) + 0.5) * h;
        f.valid[k] = fx * fx + fy * fy + fz * fz <= R * R ? 1 : 0;
        // Nearest point of the cell to the centre outside the sphere: the cell is wholly outside.
        const double nx = std::max(0.0, (std::abs(ix - half) - 0.5) * h),
                     ny = std::max(0.0, (std::abs(iy - half) - 0.5) * h),
                     nz = std::max(0.0, (std::abs(iz - half) - 0.5) * h);
        if (!sample_outside && nx * nx + ny * ny + nz * nz > R * R) f.samples[k] = 0;
      }
  return f;
}

}  // namespace dem::testing
