// The rough wall of SPEC "Walls": a rigid monolayer of fixed spheres of diameter d_w whose centres
// lie on the sphere of radius R + d_w/2, so that their inner surfaces are at R. Wall particles are
// fixed in the tumbler's frame: they are generated once (core/scene/rough_wall_generator.h), binned
// once in that frame (here), and never integrated.
#pragma once

#include <cassert>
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

  // Calls f(k) for every wall particle k whose centre is within `radius` (<= max_query_radius) of
  // p, p in the tumbler frame. Order is deterministic.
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
  assert(radius <= cell_);
  const double r2 = radius * radius;
  int c[3];
  for (int a = 0; a < 3; ++a) {
    // floor, not truncation, for points below lo_; clamped to [-1, n_] so that any query, even far
    // outside the grid or not finite, stays defined (no centre lies within a cell of such a point).
    const double t = std::floor((p[a] - lo_) / cell_);
    c[a] = t >= -1.0 ? (t <= n_ ? static_cast<int>(t) : n_) : -1;
  }
  for (int iz = c[2] - 1; iz <= c[2] + 1; ++iz) {
    if (iz < 0 || iz >= n_) continue;
    for (int iy = c[1] - 1; iy <= c[1] + 1; ++iy) {
      if (iy < 0 || iy >= n_) continue;
      for (int ix = c[0] - 1; ix <= c[0] + 1; ++ix) {
        if (ix < 0 || ix >= n_) continue;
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
