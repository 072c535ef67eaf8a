#include "core/analysis/recirculation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/scene/sim_config.h"

namespace dem {

RecirculationTracker::RecirculationTracker(double omega, double tumbler_radius,
                                           RecirculationOptions options)
    : omega_(omega) {
  const double wall_speed = std::abs(omega) * tumbler_radius;
  enter2_ = std::pow(options.enter_fraction * wall_speed, 2);
  leave2_ = std::pow(options.leave_fraction * wall_speed, 2);
  min_bed_s_ = omega != 0.0 ? options.min_bed_fraction * 2.0 * kPi / std::abs(omega) : 0.0;
}

void RecirculationTracker::Observe(const Particles& p, double t_s) {
  const size_t n = p.size();
  if (in_layer_.size() < n) {
    in_layer_.resize(n, 0);
    last_entry_s_.resize(n, std::numeric_limits<double>::quiet_NaN());
    exit_s_.resize(n, -std::numeric_limits<double>::infinity());
    interval_sum_s_.resize(n, 0.0);
    intervals_.resize(n, 0);
    entries_.resize(n, 0);
  }
  const bool first = observations_ == 0;
  if (first) first_s_ = t_s;
  const bool counting = !std::isnan(count_from_s_);  // this observation's entries are in W
  for (size_t k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(p.id[k]);
    if (i >= in_layer_.size()) continue;
    const Vec3& x = p.x[k];
    const Vec3 u = p.v[k] - omega_ * Vec3(0.0, -x.z(), x.y());
    const double u2 = u.squaredNorm();
    if (in_layer_[i]) {
      if (u2 < leave2_) {
        in_layer_[i] = 0;
        exit_s_[i] = t_s;
      }
      continue;
    }
    if (u2 <= enter2_) continue;
    in_layer_[i] = 1;
    if (first) continue;  // already in the layer when the window opened: entry time unknown
    if (t_s - exit_s_[i] < min_bed_s_) continue;  // a dip, not a trip through the bed
    if (counting) ++entries_[i];
    if (!std::isnan(last_entry_s_[i])) {
      interval_sum_s_[i] += t_s - last_entry_s_[i];
      ++intervals_[i];
    }
    last_entry_s_[i] = t_s;
  }
  // W starts once the dip test can look back min_bed_s_ within the window (see the header).
  if (!counting && t_s - first_s_ >= min_bed_s_) count_from_s_ = t_s;
  last_s_ = t_s;
  ++observations_;
}

Recirculation RecirculationTracker::Result() const {
  Recirculation r;
  double sum = 0.0;
  for (size_t i = 0; i < intervals_.size(); ++i) {
    if (intervals_[i] == 0) continue;
    sum += interval_sum_s_[i] / intervals_[i];
    ++r.complete_trips_particles;
    r.intervals += intervals_[i];
  }
  if (r.complete_trips_particles > 0)
    r.complete_trips_time_s = sum / static_cast<double>(r.complete_trips_particles);

  r.particles = static_cast<int64_t>(entries_.size());
  double sum_n2 = 0.0;
  for (const int32_t e : entries_) {
    r.entries += e;
    if (e > 0) ++r.particles_entered;
    sum_n2 += static_cast<double>(e) * e;
  }
  if (std::isnan(count_from_s_)) return r;
  r.window_s = last_s_ - count_from_s_;
  if (r.entries == 0 || r.window_s <= 0.0) return r;
  const double n = static_cast<double>(r.particles), e = static_cast<double>(r.entries);
  r.time_s = n * r.window_s / e;
  if (r.particles > 1) {
    const double mean = e / n;
    const double var = std::max(0.0, (sum_n2 - n * mean * mean) / (n - 1.0));
    r.time_se_s = r.time_s * std::sqrt(n * var) / e;
  }
  return r;
}

}  // namespace dem
