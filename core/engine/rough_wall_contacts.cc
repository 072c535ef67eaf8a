#include "core/engine/rough_wall_contacts.h"

#include <algorithm>
#include <string>

#include <omp.h>

#include "core/engine/neighbor_list.h"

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
  // particles beyond R - r - skin can reach one before the next build. Each thread lists a
  // contiguous block of rows; the blocks are concatenated in thread order, so the result does not
  // depend on the thread count. (On a 1 mm bed the shell is some 60,000 particles, rebuilt every
  // 150 steps: a serial build there held up the second thread.)
  const int nt = std::max(1, threads);
  std::vector<uint32_t> count(n, 0);
  std::vector<std::vector<uint32_t>> rows_of(nt), cols_of(nt);
  std::vector<std::vector<Vec3>> ref_of(nt);
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
    const int t = omp_get_thread_num(), m = omp_get_num_threads();
    std::vector<uint32_t>& rows = rows_of[t];
    std::vector<uint32_t>& cols = cols_of[t];
    std::vector<Vec3>& refs = ref_of[t];
    std::vector<uint32_t> row;
    for (size_t i = n * t / m; i < n * (t + 1) / m; ++i) {
      const double inner = tumbler_radius_ - p.radius[i] - skin_;
      if (inner > 0.0 && p.x[i].squaredNorm() <= inner * inner) continue;
      const Vec3 xt = RotateX(p.x[i], c, -s);  // tumbler frame
      row.clear();
      wall_->ForEachWithin(xt, p.radius[i] + rw + skin_,
                           [&](size_t k) { row.push_back(static_cast<uint32_t>(k)); });
      if (row.empty()) continue;
      std::sort(row.begin(), row.end());
      rows.push_back(static_cast<uint32_t>(i));
      refs.push_back(xt);
      cols.insert(cols.end(), row.begin(), row.end());
      count[i] = static_cast<uint32_t>(row.size());
    }
  }
  particles_.clear();
  x_ref_tumbler_.clear();
  k_.clear();
  for (int t = 0; t < nt; ++t) {
    particles_.insert(particles_.end(), rows_of[t].begin(), rows_of[t].end());
    x_ref_tumbler_.insert(x_ref_tumbler_.end(), ref_of[t].begin(), ref_of[t].end());
    k_.insert(k_.end(), cols_of[t].begin(), cols_of[t].end());
  }
  start_.assign(n + 1, 0);
  for (size_t i = 0; i < n; ++i) start_[i + 1] = start_[i] + count[i];

  if (keep_history_) {
    zeta_.assign(k_.size(), Vec3::Zero());
    if (!old_k.empty()) {
      const int64_t m = static_cast<int64_t>(particles_.size());
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
      for (int64_t q = 0; q < m; ++q) {
        const uint32_t i = particles_[q];
        const uint32_t oi = previous_index.empty() ? i : previous_index[i];
        for (uint32_t e = start_[i]; e < start_[i + 1]; ++e) {
          if (const Vec3* h = FindHistory(old_start, old_k, old_zeta, oi, k_[e])) zeta_[e] = *h;
        }
      }
    }
  }
}

// Restored arrays are checked as the force loop uses them: rows ascending in the CSR, candidate
// particles exactly the non-empty rows (ascending, for the threads' binary search), wall indices
// within the wall.
void RoughWallContacts::Visit(Archive& ar, size_t n) {
  ar.Field("skin", skin_);
  ar.Field("particles", particles_);
  ar.Field("x_ref_tumbler", x_ref_tumbler_);
  ar.Field("start", start_);
  ar.Field("k", k_);
  ar.Field("zeta", zeta_);
  if (!ar.loading()) return;
  const std::string bad = "rough_wall_contacts: arrays inconsistent with " + std::to_string(n) +
                          " particles and " + std::to_string(wall_->size()) + " wall particles";
  if (start_.size() != n + 1 || start_[0] != 0 || k_.size() != start_[n] ||
      x_ref_tumbler_.size() != particles_.size() || (keep_history_ && zeta_.size() != k_.size()))
    return ar.Fail(bad);
  size_t q = 0;  // next entry of particles_
  for (size_t i = 0; i < n; ++i) {
    if (start_[i + 1] < start_[i]) return ar.Fail(bad);
    if (start_[i + 1] == start_[i]) continue;
    if (q >= particles_.size() || particles_[q] != i) return ar.Fail(bad);
    ++q;
  }
  if (q != particles_.size()) return ar.Fail(bad);
  for (uint32_t k : k_)
    if (k >= wall_->size()) return ar.Fail(bad);
}

bool RoughWallContacts::NeedsRebuild(const Particles& p, double theta, ThreadTeam* team) const {
  const double c = std::cos(theta), s = std::sin(theta);
  const double limit2 = skin_ * skin_;
  const size_t m = particles_.size();
  auto worst_of = [&](size_t q0, size_t q1) {
    double worst = 0.0;
    for (size_t q = q0; q < q1; ++q) {
      const Vec3 xt = RotateX(p.x[particles_[q]], c, -s);
      worst = std::max(worst, (xt - x_ref_tumbler_[q]).squaredNorm());
    }
    return worst;
  };
  // Every step, over the whole wall shell: shared between the threads once the shell is large
  // enough to pay for waking them (a few microseconds).
  if (team == nullptr || team->size() == 1 || m <= 512) return worst_of(0, m) > limit2;
  std::vector<double> worst(team->size(), 0.0);
  team->Run([&](int t, int nt) { worst[t] = worst_of(m * t / nt, m * (t + 1) / nt); });
  return *std::max_element(worst.begin(), worst.end()) > limit2;
}

}  // namespace dem

namespace dem {

std::vector<std::pair<uint32_t, uint32_t>> RoughWallContacts::TouchingPairs(const Particles& p,
                                                                            double theta) const {
  const double c = std::cos(theta), s = std::sin(theta);
  const double rw = 0.5 * wall_->diameter();
  std::vector<std::pair<uint32_t, uint32_t>> out;
  for (uint32_t i : particles_) {
    for (uint32_t q = start_[i]; q < start_[i + 1]; ++q) {
      const Vec3 centre = RotateX(wall_->centre(k_[q]), c, s);
      const double reach = p.radius[i] + rw;
      if ((p.x[i] - centre).squaredNorm() < reach * reach) out.emplace_back(i, k_[q]);
    }
  }
  return out;
}

}  // namespace dem
