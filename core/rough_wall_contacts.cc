#include "core/rough_wall_contacts.h"

#include <algorithm>

#include "core/neighbor_list.h"

namespace dem {

void RoughWallContacts::Build(const Particles& p, double theta,
                              const std::vector<uint32_t>& previous_index, int threads) {
  const size_t n = p.size();
  const double c = std::cos(theta), s = std::sin(theta);
  const double rw = 0.5 * wall_->diameter();

  std::vector<uint32_t> old_start, old_k;
  std::vector<Vec3> old_zeta;
  old_start.swap(start_);
  old_k.swap(k_);
  old_zeta.swap(zeta_);

  // A particle touching a wall sphere has |x| >= R - r (wall inner surfaces are at R), so only
  // particles beyond R - r - skin can reach one before the next build.
  particles_.clear();
  x_ref_tumbler_.clear();
  start_.assign(n + 1, 0);
  k_.clear();
  std::vector<uint32_t> row;
  for (size_t i = 0; i < n; ++i) {
    start_[i] = static_cast<uint32_t>(k_.size());
    const double inner = tumbler_radius_ - p.radius[i] - skin_;
    if (inner > 0.0 && p.x[i].squaredNorm() <= inner * inner) continue;
    const Vec3 xt = RotateX(p.x[i], c, -s);  // tumbler frame
    row.clear();
    wall_->ForEachWithin(xt, p.radius[i] + rw + skin_,
                         [&](size_t k) { row.push_back(static_cast<uint32_t>(k)); });
    if (row.empty()) continue;
    std::sort(row.begin(), row.end());
    particles_.push_back(static_cast<uint32_t>(i));
    x_ref_tumbler_.push_back(xt);
    k_.insert(k_.end(), row.begin(), row.end());
  }
  start_[n] = static_cast<uint32_t>(k_.size());

  if (keep_history_) {
    zeta_.assign(k_.size(), Vec3::Zero());
    if (!old_k.empty()) {
      for (const uint32_t i : particles_) {
        const uint32_t oi = previous_index.empty() ? i : previous_index[i];
        for (uint32_t e = start_[i]; e < start_[i + 1]; ++e) {
          if (const Vec3* h = FindHistory(old_start, old_k, old_zeta, oi, k_[e])) zeta_[e] = *h;
        }
      }
    }
  }
  (void)threads;  // the candidate shell is a small part of the bed; a serial build is cheap
}

bool RoughWallContacts::NeedsRebuild(const Particles& p, double theta, int threads) const {
  const double c = std::cos(theta), s = std::sin(theta);
  const double limit2 = 0.25 * skin_ * skin_;
  const int64_t m = static_cast<int64_t>(particles_.size());
  // Every step, over the whole wall shell: shared between the threads once the shell is large
  // enough to pay for a fork and join (a few microseconds).
  double worst = 0.0;
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && m > 512) \
    reduction(max : worst)
  for (int64_t q = 0; q < m; ++q) {
    const Vec3 xt = RotateX(p.x[particles_[q]], c, -s);
    worst = std::max(worst, (xt - x_ref_tumbler_[q]).squaredNorm());
  }
  return worst > limit2;
}

}  // namespace dem
