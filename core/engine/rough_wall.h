// The rough wall of SPEC "Walls": a rigid monolayer of fixed spheres of diameter d_w whose centres
// lie on the sphere of radius R + d_w/2, so that their inner surfaces are at R. Wall particles are
// fixed in the tumbler's frame: they are generated once (core/scene/rough_wall_generator.h), binned
// once in that frame (here), and never integrated.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace dem {

// Wall particles binned in a uniform grid in the tumbler frame, built once.
class RoughWall {
 public:
  // `max_query_radius`: the largest radius ForEachWithin will be asked for (sets the cell size; the
  // cell grows beyond it where the grid would otherwise take more than ~8 cells per wall particle).
  // Centre indices are kept as given.
  RoughWall(std::vector<Eigen::Vector3d> centres, double dw, double max_query_radius);

  size_t size() const { return centres_.size(); }
  double diameter() const { return dw_; }
  const Eigen::Vector3d& centre(size_t k) const { return centres_[k]; }
  const std::vector<Eigen::Vector3d>& centres() const { return centres_; }

  // Calls f(k) for every wall particle k whose centre is within `radius` of p, p in the tumbler
  // frame. Order is deterministic. Up to max_query_radius a query visits 27 cells; beyond it more.
  template <class F>
  void ForEachWithin(const Eigen::Vector3d& p, double radius, F&& f) const;

 private:
  std::vector<Eigen::Vector3d> centres_;
  double dw_;
  double cell_;  // grid cell edge, >= max_query_radius (larger to bound memory)
  double lo_;    // grid covers [lo_, lo_ + n_ * cell_)^3
  int n_;        // cells per axis
  std::vector<uint32_t> cell_start_;  // n_^3 + 1 offsets into order_ (CSR)
  std::vector<uint32_t> order_;       // wall indices sorted by cell
};

template <class F>
void RoughWall::ForEachWithin(const Eigen::Vector3d& p, double radius, F&& f) const {
  const double r2 = radius * radius;
  // A radius above the cell (a caller with a larger skin than the wall was built for) widens the
  // block searched, rather than missing centres; up to the cell it is the 3 x 3 x 3 block. Counted
  // in double and capped, so that no radius reaches an undefined cast (NaN finds nothing).
  const double span = std::ceil(radius / cell_);
  if (!(span >= 0.0)) return;
  const int reach = span > 1.0 ? static_cast<int>(std::min(span, static_cast<double>(n_))) : 1;
  int c[3];
  for (int a = 0; a < 3; ++a) {
    // floor, not truncation, for points below lo_; clamped to [-reach, n_ + reach - 1] so that any
    // query, even far outside the grid or not finite, stays defined (no centre lies within
    // `reach` cells of such a point).
    const double t = std::floor((p[a] - lo_) / cell_);
    const double lo = -reach, hi = n_ + reach - 1;
    c[a] = t >= lo ? (t <= hi ? static_cast<int>(t) : static_cast<int>(hi)) : static_cast<int>(lo);
  }
  for (int iz = std::max(c[2] - reach, 0); iz <= std::min(c[2] + reach, n_ - 1); ++iz) {
    for (int iy = std::max(c[1] - reach, 0); iy <= std::min(c[1] + reach, n_ - 1); ++iy) {
      for (int ix = std::max(c[0] - reach, 0); ix <= std::min(c[0] + reach, n_ - 1); ++ix) {
        const size_t cell = (static_cast<size_t>(iz) * n_ + iy) * n_ + ix;
        for (uint32_t s = cell_start_[cell]; s < cell_start_[cell + 1]; ++s) {
          const uint32_t k = order_[s];
          if ((centres_[k] - p).squaredNorm() <= r2) f(k);
        }
      }
    }
  }
}

}  // namespace dem
