#include "core/engine/neighbor_list.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <omp.h>

namespace dem {

namespace {

// A coordinate beyond this (m), or not finite, is a stray's: no scene comes within orders of
// magnitude of it, so the particle has escaped or the run has blown up. Strays are left out of the
// grid's box and cells, so that one of them can neither make the grid degenerate nor reach a
// float-to-int cast; the stability guards then end the run, naming the particle.
constexpr double kMaxCoordinate = 1e3;

bool InRange(const Vec3& x) {
  return std::abs(x[0]) <= kMaxCoordinate && std::abs(x[1]) <= kMaxCoordinate &&
         std::abs(x[2]) <= kMaxCoordinate;  // false for NaN
}

}  // namespace

void CellGrid::Bin(const std::vector<Vec3>& x, double cell_edge) {
  const size_t n = x.size();
  Vec3 lo = Vec3::Constant(0.0), hi = Vec3::Constant(0.0);
  bool first = true;
  strays_ = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!InRange(x[i])) {
      ++strays_;
    } else if (first) {
      lo = hi = x[i];
      first = false;
    } else {
      lo = lo.cwiseMin(x[i]);
      hi = hi.cwiseMax(x[i]);
    }
  }
  inv_edge_ = 1.0 / cell_edge;
  for (int a = 0; a < 3; ++a) {
    lo_[a] = lo[a];
    // Capped in double: the cast itself would be undefined beyond int.
    const double extent = std::floor((hi[a] - lo[a]) * inv_edge_);
    n_[a] = 1 + (extent > 0.0 ? static_cast<int>(std::min(extent, 1023.0)) : 0);
  }
  CapCells(x, std::max<double>(kMinCellCap, 8.0 * static_cast<double>(n)));
  int axes[3] = {0, 1, 2};  // by extent, smallest first; ties keep x, y, z
  std::stable_sort(axes, axes + 3, [&](int a, int b) { return n_[a] < n_[b]; });
  stride_[axes[0]] = 1;
  stride_[axes[1]] = static_cast<size_t>(n_[axes[0]]);
  stride_[axes[2]] = static_cast<size_t>(n_[axes[0]]) * n_[axes[1]];
  const size_t cells = static_cast<size_t>(n_[0]) * n_[1] * n_[2];
  // One more bin past the grid holds the strays: they stay in `order` (a permutation of all
  // particles) but in no cell a search visits.
  stray_bin_ = static_cast<uint32_t>(cells);
  cell_start.assign(cells + 2, 0);
  cell_of.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const size_t c = InRange(x[i]) ? CellIndex(CellCoord(x[i][0], 0), CellCoord(x[i][1], 1),
                                               CellCoord(x[i][2], 2))
                                   : cells;
    cell_of[i] = static_cast<uint32_t>(c);
    ++cell_start[c + 1];
  }
  for (size_t c = 0; c <= cells; ++c) cell_start[c + 1] += cell_start[c];
  order.resize(n);
  std::vector<uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
  for (size_t i = 0; i < n; ++i) order[fill[cell_of[i]]++] = static_cast<uint32_t>(i);
}

// A particle far from the others (escaped, or a run blowing up, before the guards see it) would
// stretch the grid over up to 1024^3 cells (4 GiB of cell_start; found by checkpoint_fuzz). Past
// the cap, the longest axes are halved until the grid fits, each over a window centred on the
// median particle so that the bed keeps its cells; particles outside the window are clamped into
// its edge cells, which costs distance tests, never a pair. A bed alone never reaches the cap
// (about one cell per particle), so its grid is the same as without it.
void CellGrid::CapCells(const std::vector<Vec3>& x, double max_cells) {
  const auto cells = [&] { return static_cast<double>(n_[0]) * n_[1] * n_[2]; };
  if (cells() <= max_cells) return;
  const int full[3] = {n_[0], n_[1], n_[2]};
  while (cells() > max_cells) {
    int a = 0;
    for (int b = 1; b < 3; ++b) a = n_[b] > n_[a] ? b : a;
    n_[a] = std::max(1, n_[a] / 2);
  }
  std::vector<double> c;
  c.reserve(x.size());
  for (int a = 0; a < 3; ++a) {
    if (n_[a] == full[a]) continue;
    c.clear();
    for (const Vec3& p : x)
      if (InRange(p)) c.push_back(p[a]);
    std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
    lo_[a] = std::max(lo_[a], c[c.size() / 2] - 0.5 * n_[a] / inv_edge_);
  }
}

int CellGrid::CellCoord(double value, int axis) const {
  // Clamped in double, then cast: defined for any value (NaN goes to cell 0).
  const double t = std::floor((value - lo_[axis]) * inv_edge_);
  if (!(t > 0.0)) return 0;
  return t < n_[axis] - 1 ? static_cast<int>(t) : n_[axis] - 1;
}

void NeighborList::AddRowWork(const std::vector<uint32_t>& extra) {
  if (work_.empty()) return;
  uint64_t added = 0;
  for (size_t i = 0; i + 1 < work_.size() && i < extra.size(); ++i) {
    added += extra[i];
    work_[i + 1] += added;
  }
  for (size_t i = extra.size() + 1; i < work_.size(); ++i) work_[i] += added;
}

const Vec3* FindHistory(const std::vector<uint32_t>& start, const std::vector<uint32_t>& cols,
                        const std::vector<Vec3>& hist, uint32_t i, uint32_t j) {
  if (i + 1 >= start.size()) return nullptr;
  const auto first = cols.begin() + start[i];
  const auto last = cols.begin() + start[i + 1];
  const auto it = std::lower_bound(first, last, j);
  if (it == last || *it != j) return nullptr;
  return &hist[static_cast<size_t>(it - cols.begin())];
}

void NeighborList::Visit(Archive& ar, size_t n) {
  ar.Field("skin", skin_);
  ar.Field("builds", builds_);
  ar.CheckCount("neighbor_list: builds", builds_);
  ar.Field("start", start_);
  ar.Field("j", j_);
  ar.Field("zeta", zeta_);
  ar.Field("touching", touching_);
  ar.Field("reach", reach_);
  ar.Field("work", work_);
  ar.Field("x_ref", x_ref_);
  if (!ar.loading()) return;
  const bool rows = start_.size() == n + 1 && reach_.size() == n + 1 && work_.size() == n + 1 &&
                    x_ref_.size() == n && start_[0] == 0 && j_.size() == start_[n];
  const bool history = keep_history_ ? zeta_.size() == j_.size() && touching_.size() == j_.size()
                                     : zeta_.empty() && touching_.empty();
  const std::string bad =
      "neighbor_list: arrays inconsistent with " + std::to_string(n) + " particles";
  if (!rows || !history) return ar.Fail(bad);
  // As the pair loop reads them: rows ascending in j_, partners j > i within the particles, rows
  // sorted (FindHistory searches them), reach_ and work_ as Build makes them (the threads' split).
  for (size_t i = 0; i < n; ++i) {
    if (start_[i + 1] < start_[i] || start_[i + 1] > j_.size()) return ar.Fail(bad);
    for (uint32_t s = start_[i]; s < start_[i + 1]; ++s) {
      if (j_[s] <= i || j_[s] >= n || (s > start_[i] && j_[s] <= j_[s - 1])) return ar.Fail(bad);
    }
    const uint32_t reach =
        start_[i + 1] > start_[i] ? std::max(reach_[i], j_[start_[i + 1] - 1] + 1) : reach_[i];
    if (reach_[i + 1] != reach || work_[i + 1] < work_[i]) return ar.Fail(bad);
  }
  if (reach_[0] != 0 || work_[0] != 0) return ar.Fail(bad);
}

void NeighborList::Build(const Particles& p, const std::vector<uint32_t>& previous_index,
                         int threads) {
  const size_t n = p.size();
  double r_max = 0.0;
  for (size_t i = 0; i < n; ++i) r_max = std::max(r_max, p.radius[i]);
  grid_.Bin(p.x, 2.0 * r_max + skin_);

  OldList old;
  if (keep_history_) {
    old.start.swap(start_);
    old.j.swap(j_);
    old.zeta.swap(zeta_);
  }
  std::vector<uint32_t> count(n, 0);
  std::vector<std::vector<uint32_t>> cols(threads);
  FindRows(p, threads, count, cols);
  PackRows(count, cols);
  const std::vector<uint32_t> touch_count = MarkTouching(p, previous_index, old, threads);
  work_.assign(n + 1, 0);
  for (size_t i = 0; i < n; ++i)
    work_[i + 1] = work_[i] + kRowWeight + count[i] + kTouchingWeight * touch_count[i];
  x_ref_ = p.x;
  ++builds_;
}

// Each thread takes a contiguous block of rows; rows are concatenated in thread order, so the list
// does not depend on the thread count. The candidate test is branch-free (every candidate is
// written, the end advanced by 0 or 1), and reads the arrays through local pointers: half the
// candidates are j < i and most of the others are out of reach, so a branch per candidate
// mispredicted often, and through the vectors the pointers were reloaded after each write.
void NeighborList::FindRows(const Particles& p, int threads, std::vector<uint32_t>& count,
                            std::vector<std::vector<uint32_t>>& cols) const {
  const size_t n = p.size();
  const CellGrid& g = grid_;
  const double* const xs = Flat(p.x);
  const double* const rad = p.radius.data();
  const uint32_t* const order = g.order.data();
  const uint32_t* const cell_start = g.cell_start.data();
  const double skin = skin_;
#pragma omp parallel num_threads(threads) if (threads > 1)
  {
    const int t = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    const size_t i0 = n * t / nt, i1 = n * (t + 1) / nt;
    std::vector<uint32_t>& mine = cols[t];
    mine.clear();
    mine.reserve((i1 - i0) * 8);
    std::vector<uint32_t> row(256);  // one row's candidates that pass
    for (size_t i = i0; i < i1; ++i) {
      if (g.IsStray(i)) continue;  // no partners: the guards end the run
      const double xi0 = xs[3 * i], xi1 = xs[3 * i + 1], xi2 = xs[3 * i + 2];
      const double ri = rad[i] + skin;
      const uint32_t self = static_cast<uint32_t>(i);
      const int cx = g.CellCoord(xi0, 0), cy = g.CellCoord(xi1, 1), cz = g.CellCoord(xi2, 2);
      uint32_t m = 0;
      for (int iz = std::max(cz - 1, 0); iz <= std::min(cz + 1, g.nz() - 1); ++iz) {
        for (int iy = std::max(cy - 1, 0); iy <= std::min(cy + 1, g.ny() - 1); ++iy) {
          for (int ix = std::max(cx - 1, 0); ix <= std::min(cx + 1, g.nx() - 1); ++ix) {
            const size_t c = g.CellIndex(ix, iy, iz);
            const uint32_t s0 = cell_start[c], s1 = cell_start[c + 1];
            if (row.size() < m + (s1 - s0)) row.resize(2 * (m + (s1 - s0)));
            uint32_t* const out = row.data();
            for (uint32_t s = s0; s < s1; ++s) {
              const uint32_t j = order[s];
              const double* xj = xs + 3 * static_cast<size_t>(j);
              const double d0 = xj[0] - xi0, d1 = xj[1] - xi1, d2 = xj[2] - xi2;
              const double cut = ri + rad[j];
              out[m] = j;
              m += static_cast<uint32_t>(j > self) &
                   static_cast<uint32_t>(d0 * d0 + d1 * d1 + d2 * d2 < cut * cut);
            }
          }
        }
      }
      std::sort(row.begin(), row.begin() + m);
      mine.insert(mine.end(), row.begin(), row.begin() + m);
      count[i] = m;
    }
  }
}

void NeighborList::PackRows(const std::vector<uint32_t>& count,
                            const std::vector<std::vector<uint32_t>>& cols) {
  const size_t n = count.size();
  start_.assign(n + 1, 0);
  for (size_t i = 0; i < n; ++i) start_[i + 1] = start_[i] + count[i];
  j_.resize(start_[n]);
  size_t offset = 0;
  for (const std::vector<uint32_t>& rows : cols) {
    std::copy(rows.begin(), rows.end(), j_.begin() + offset);
    offset += rows.size();
  }
  reach_.assign(n + 1, 0);
  for (size_t i = 0; i < n; ++i) {  // rows are sorted: a row's last column is its largest
    reach_[i + 1] =
        start_[i + 1] > start_[i] ? std::max(reach_[i], j_[start_[i + 1] - 1] + 1) : reach_[i];
  }
}

std::vector<uint32_t> NeighborList::MarkTouching(const Particles& p,
                                                 const std::vector<uint32_t>& previous_index,
                                                 const OldList& old, int threads) {
  const size_t n = p.size();
  std::vector<uint32_t> touch_count(n, 0);
  if (keep_history_) {
    zeta_.assign(j_.size(), Vec3::Zero());
    touching_.assign(j_.size(), 0);
  }
  const bool have_old = keep_history_ && !old.j.empty();
  const bool same_index = previous_index.empty();
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (int64_t ii = 0; ii < static_cast<int64_t>(n); ++ii) {
    const uint32_t i = static_cast<uint32_t>(ii);
    for (uint32_t s = start_[i]; s < start_[i + 1]; ++s) {
      const uint32_t j = j_[s];
      const double touch = p.radius[i] + p.radius[j];
      // Only touching pairs carry a history: a pair apart now gets a fresh spring at its next
      // contact, whatever it held before.
      if ((p.x[j] - p.x[i]).squaredNorm() >= touch * touch) continue;
      ++touch_count[i];
      if (!keep_history_) continue;
      touching_[s] = 1;
      if (!have_old) continue;
      const uint32_t oi = same_index ? i : previous_index[i];
      const uint32_t oj = same_index ? j : previous_index[j];
      // The history is the displacement of the lower index relative to the higher one.
      if (oi < oj) {
        if (const Vec3* h = FindHistory(old.start, old.j, old.zeta, oi, oj)) zeta_[s] = *h;
      } else {
        if (const Vec3* h = FindHistory(old.start, old.j, old.zeta, oj, oi)) zeta_[s] = -*h;
      }
    }
  }
  return touch_count;
}

}  // namespace dem
