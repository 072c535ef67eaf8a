#include "core/analysis/mean_field_accumulator.h"

#include <cmath>
#include <limits>

#include "core/analysis/observables.h"
#include "core/scene/sim_config.h"

namespace dem {

MeanFieldAccumulator::MeanFieldAccumulator(double tumbler_radius, double cell_edge)
    : radius_(tumbler_radius), h_(cell_edge) {
  half_ = GridHalfCells(tumbler_radius, cell_edge);
  n_ = 2 * half_ + 1;
  const size_t cells = static_cast<size_t>(n_) * n_ * n_;
  mass_.assign(cells, 0.0);
  momentum_.assign(3 * cells, 0.0);
  volume_.assign(cells, 0.0);
  count_.assign(cells, 0);
}

void MeanFieldAccumulator::Accumulate(const Particles& p) {
  const double inv_h = 1.0 / h_;
  for (size_t i = 0; i < p.size(); ++i) {
    int c[3];
    bool inside = true;
    for (int a = 0; a < 3; ++a) {
      // Tested in double: a non-finite or far position never reaches the cast.
      const double t = std::floor(p.x[i][a] * inv_h + 0.5) + half_;
      inside = inside && t >= 0.0 && t < n_;
      c[a] = inside ? static_cast<int>(t) : 0;
    }
    if (!inside) continue;
    const size_t k = Index(c[0], c[1], c[2]);
    const double m = p.mass[i];
    const double r = p.radius[i];
    mass_[k] += m;
    for (int a = 0; a < 3; ++a) momentum_[3 * k + a] += m * p.v[i][a];
    volume_[k] += 4.0 / 3.0 * kPi * r * r * r;
    ++count_[k];
  }
  ++snapshots_;
}

MeanFields MeanFieldAccumulator::Result(double window_start_s, double window_end_s) const {
  MeanFields f;
  f.nx = f.ny = f.nz = n_;
  for (double& o : f.origin) o = -half_ * h_;
  f.spacing = h_;
  f.window_start_s = window_start_s;
  f.window_end_s = window_end_s;
  const size_t cells = mass_.size();
  f.velocity.assign(3 * cells, 0.0);
  f.compacity.assign(cells, 0.0);
  f.samples = count_;
  f.valid.assign(cells, 0);
  const double norm = snapshots_ > 0 ? 1.0 / (static_cast<double>(snapshots_) * h_ * h_ * h_) : 0.0;
  for (int iz = 0; iz < n_; ++iz)
    for (int iy = 0; iy < n_; ++iy)
      for (int ix = 0; ix < n_; ++ix) {
        const size_t k = Index(ix, iy, iz);
        if (mass_[k] > 0.0)
          for (int a = 0; a < 3; ++a) f.velocity[3 * k + a] = momentum_[3 * k + a] / mass_[k];
        f.compacity[k] = volume_[k] * norm;
        // Farthest corner from the centre.
        const double fx = (std::abs(ix - half_) + 0.5) * h_;
        const double fy = (std::abs(iy - half_) + 0.5) * h_;
        const double fz = (std::abs(iz - half_) + 0.5) * h_;
        f.valid[k] = (fx * fx + fy * fy + fz * fz <= radius_ * radius_) ? 1 : 0;
      }
  return f;
}

FieldFrame MeanFieldAccumulator::Frame(double window_start_s, double window_end_s) const {
  FieldFrame fr;
  fr.window_start_s = window_start_s;
  fr.window_end_s = window_end_s;
  fr.samples = snapshots_;
  // Fine grids are merged in blocks of f x f cells, so that a frame stays far below gRPC's message
  // limit whatever the grid (kMaxSliceCells per axis: under 200 kB).
  const int f = (n_ + kMaxSliceCells - 1) / kMaxSliceCells;
  const int nc = (n_ + f - 1) / f;
  fr.slice_ny = nc;
  fr.slice_nz = nc;
  fr.slice_cell = h_ * f;
  const size_t cells = static_cast<size_t>(nc) * nc;
  std::vector<double> volume(cells, 0.0), mass(cells, 0.0), py(cells, 0.0), pz(cells, 0.0);
  std::vector<int> fine(cells, 0);
  for (int iy = 0; iy < n_; ++iy)
    for (int iz = 0; iz < n_; ++iz) {
      const size_t k = Index(half_, iy, iz);
      const size_t s = static_cast<size_t>(iy / f) * nc + iz / f;
      volume[s] += volume_[k];
      mass[s] += mass_[k];
      py[s] += momentum_[3 * k + 1];
      pz[s] += momentum_[3 * k + 2];
      ++fine[s];
    }
  fr.slice_compacity.assign(cells, 0.0f);
  fr.slice_vy.assign(cells, 0.0f);
  fr.slice_vz.assign(cells, 0.0f);
  const double norm = snapshots_ > 0 ? 1.0 / (static_cast<double>(snapshots_) * h_ * h_ * h_) : 0.0;
  for (size_t s = 0; s < cells; ++s) {
    if (fine[s] > 0) fr.slice_compacity[s] = static_cast<float>(volume[s] * norm / fine[s]);
    if (mass[s] > 0.0) {
      fr.slice_vy[s] = static_cast<float>(py[s] / mass[s]);
      fr.slice_vz[s] = static_cast<float>(pz[s] / mass[s]);
    }
  }
  const BulkObservables b = ComputeBulkObservables(Result(window_start_s, window_end_s), radius_);
  fr.angle_of_repose_deg = b.angle.angle_deg;
  fr.flowing_layer_thickness_m = b.flowing_layer.centre_thickness_m;
  fr.surface_speed_m_s = b.surface_speed.speed_m_s;
  return fr;
}

}  // namespace dem
