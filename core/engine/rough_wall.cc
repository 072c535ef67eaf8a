// The rough wall's one-off binning in the tumbler frame (its generation is
// core/scene/rough_wall_generator.cc).
#include "core/engine/rough_wall.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace dem {

RoughWall::RoughWall(std::vector<Eigen::Vector3d> centres, double dw, double max_query_radius)
    : centres_(std::move(centres)), dw_(dw) {
  if (!(max_query_radius > 0.0) || !std::isfinite(max_query_radius)) {
    throw std::invalid_argument("RoughWall: max_query_radius must be positive");
  }
  if (centres_.size() >= std::numeric_limits<uint32_t>::max()) {
    throw std::length_error("RoughWall: too many wall particles");
  }
  // Bounding cube of the centres.
  double lo = 0.0, hi = 0.0;
  if (!centres_.empty()) {
    lo = std::numeric_limits<double>::infinity();
    hi = -lo;
    for (const Eigen::Vector3d& c : centres_) {
      if (!c.allFinite()) throw std::invalid_argument("RoughWall: a centre is not finite");
      lo = std::min(lo, c.minCoeff());
      hi = std::max(hi, c.maxCoeff());
    }
  }
  const double span = hi - lo;
  // Finite centres can still span more than a double holds; the binning's casts need a finite box.
  if (!std::isfinite(span)) throw std::invalid_argument("RoughWall: centres span no finite box");
  // The dense CSR costs 4 bytes per cell; the shell occupies only a few cells in n^2 of n^3, so
  // small query radii (0.25 mm wall with 1 mm grains: ~560^3 cells) would spend ~0.7 GB on empty
  // cells. Cap the grid at ~8 cells per wall particle (32 bytes each, ~ the centre itself): larger
  // cells stay correct (ForEachWithin needs only cell >= radius), just with more candidates.
  const double max_cells_per_axis =
      std::max(1.0, std::floor(std::cbrt(8.0 * static_cast<double>(centres_.size()) + 64.0)));
  // The 1e-9 keeps a centre exactly `radius` away, up to rounding, within the 3x3x3 block.
  cell_ = std::max(max_query_radius * (1.0 + 1e-9), span / (max_cells_per_axis - 0.5));
  n_ = static_cast<int>(std::floor(span / cell_)) + 1;  // lo_ + n_ cell_ > hi
  lo_ = lo;

  const size_t cells = static_cast<size_t>(n_) * n_ * n_;
  std::vector<size_t> cell_of(centres_.size());
  cell_start_.assign(cells + 1, 0);
  for (size_t k = 0; k < centres_.size(); ++k) {
    size_t idx[3];
    for (int a = 0; a < 3; ++a) {
      const double t = std::floor((centres_[k][a] - lo_) / cell_);
      idx[a] = static_cast<size_t>(std::clamp(t, 0.0, static_cast<double>(n_ - 1)));
    }
    cell_of[k] = (idx[2] * n_ + idx[1]) * n_ + idx[0];
    ++cell_start_[cell_of[k] + 1];
  }
  for (size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  // Counting sort, stable (within a cell wall indices ascend: the deterministic order). It advances
  // each cell's start to its end, which the shift below turns back into starts, so that no second
  // n^3 array is needed.
  order_.resize(centres_.size());
  for (size_t k = 0; k < centres_.size(); ++k) {
    order_[cell_start_[cell_of[k]]++] = static_cast<uint32_t>(k);
  }
  for (size_t c = cells; c > 0; --c) cell_start_[c] = cell_start_[c - 1];
  cell_start_[0] = 0;
}

}  // namespace dem
