// Pair forces over the neighbour list: the loop is written once, as a template over the pair
// evaluator (HOOMD style), so the contact law is inlined into it and there is no virtual call in the
// inner loop. The loop itself knows nothing of the law beyond its inputs: the pair geometry, reduced
// mass, relative velocity at the contact point and the stored history.
//
// Threads without atomics, deterministic, and balanced while they run: the rows are cut into a
// fixed number of chunks (kChunks, by estimated work, see BalancedShare) that the threads take in
// any order (dynamic schedule), because the cores of a shared machine do not run at equal speed
// from one step to the next and a fixed split leaves the faster one waiting at the barrier. A chunk
// writes the forces of its own rows straight into Particles::f; a reaction on a particle j beyond
// the chunk (only higher indices occur: the list is a half list with j > i) is appended to the
// chunk's record list for the chunk that owns j. After a barrier, each chunk adds the records aimed
// at it, source chunks in increasing order, each in the order it was written. Every force is
// therefore summed in an order fixed by the chunks alone: the same arrays whatever the number of
// threads and whichever thread took which chunk. Records stay few because the rows are sorted by
// cell (core/neighbor_list.h): a particle's neighbours sit in its own or the next chunk.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <omp.h>

#include "core/contact_law.h"
#include "core/neighbor_list.h"
#include "core/particles.h"

namespace dem {

// [begin, end) of thread t's static share of n items.
inline void StaticShare(size_t n, int t, int nt, size_t* begin, size_t* end) {
  *begin = n * static_cast<size_t>(t) / static_cast<size_t>(nt);
  *end = n * static_cast<size_t>(t + 1) / static_cast<size_t>(nt);
}

// [begin, end) of thread t's share of the rows, balanced by estimated work (`work` is the prefix sum
// of per-row costs, NeighborList::work_) rather than by row count: the dense, immobile bottom of the
// bed has several times more touching pairs per row than the loose flowing layer, and the rows are
// sorted by height, so an even split by rows would leave one thread waiting at the barrier.
inline void BalancedShare(const std::vector<uint64_t>& work, size_t n, int t, int nt,
                          size_t* begin, size_t* end) {
  auto first_at = [&](int k) -> size_t {
    if (k <= 0) return 0;
    if (k >= nt) return n;
    const double target = static_cast<double>(work[n]) * k / nt;
    // smallest i with work[i] >= target
    return static_cast<size_t>(
        std::lower_bound(work.begin(), work.begin() + static_cast<std::ptrdiff_t>(n), target,
                         [](uint64_t w, double x) { return static_cast<double>(w) < x; }) -
        work.begin());
  };
  *begin = first_at(t);
  *end = first_at(t + 1);
}

// The paper's law for a bed pair; kFriction = false drops the tangential spring and all torques.
template <bool kFriction>
struct LinearSpringDashpot {
  static constexpr bool kTangential = kFriction;
  ContactParams params;
  double dt = 0.0;

  void operator()(const double n[3], double delta, double m_eff, const double v_rel[3],
                  double zeta[3], double f[3], double f_tangential[3]) const {
    ContactKernel<kFriction>(params, n, delta, m_eff, v_rel, dt, zeta, f, f_tangential);
  }
};

class PairForceCompute {
 public:
  // Chunks of rows per call; fixed, so that the summation order does not depend on the threads.
  static constexpr int kChunks = 32;

  // Sets p.f and p.torque to the pair forces (the previous values are discarded) and returns the
  // largest overlap / (r_i + r_j) among touching pairs. Then, still inside the parallel region and
  // once the pair forces of a chunk's rows are complete, calls `rows_done(begin, end, &max_ratio)`
  // on those rows [begin, end): the caller adds there what only touches those particles (wall
  // contacts, the closing half kick) while they are in cache, without another fork and join.
  template <class Evaluator, class RowsDone>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, int threads,
                 RowsDone&& rows_done);
  template <class Evaluator>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, int threads) {
    return Compute(eval, list, p, threads, [](size_t, size_t, double*) {});
  }

 private:
  // A reaction on a particle of a later chunk: force and torque to add to particle j.
  struct Record {
    uint32_t j;
    double f[3];
    double t[3];
  };
  // records_[source * kChunks + target], reused between calls.
  std::vector<std::vector<Record>> records_;
  std::vector<std::vector<uint32_t>> hits_;  // per thread: touching entries of the current row
};

template <class Evaluator, class RowsDone>
double PairForceCompute::Compute(const Evaluator& eval, NeighborList& list, Particles& p,
                                 int threads, RowsDone&& rows_done) {
  constexpr bool kRot = Evaluator::kTangential;
  constexpr int C = kChunks;
  const size_t n = p.size();
  if (records_.size() != static_cast<size_t>(C * C)) records_.assign(C * C, {});
  if (hits_.size() < static_cast<size_t>(threads)) hits_.resize(threads);
  size_t bounds[C + 1];
  for (int c = 0; c < C; ++c) {
    size_t unused;
    BalancedShare(list.work_, n, c, C, &bounds[c], &unused);
  }
  bounds[C] = n;
  // Chunk owning particle j: bounds are increasing, so a short search from the current chunk.
  auto chunk_of = [&](size_t j, int from) {
    int c = from;
    while (j >= bounds[c + 1]) ++c;
    return c;
  };
  const uint32_t* start = list.start_.data();
  const uint32_t* cols = list.j_.data();
  Vec3* zeta = kRot ? list.zeta_.data() : nullptr;
  uint8_t* touching = kRot ? list.touching_.data() : nullptr;
  const double* xs = p.x.data()->data();
  const double* rad = p.radius.data();
  const double* vs = p.v.data()->data();
  const double* ws = p.w.data()->data();
  const double* mass = p.mass.data();
  const size_t scratch = list.max_row_;
  double max_ratio = 0.0;

#pragma omp parallel num_threads(threads) if (threads > 1) reduction(max : max_ratio)
  {
    std::vector<uint32_t>& hit_buf = hits_[omp_get_thread_num()];
    if (hit_buf.size() < scratch) hit_buf.resize(scratch);
    uint32_t* hits = hit_buf.data();
#pragma omp for schedule(dynamic, 1)
    for (int c = 0; c < C; ++c) {
      const size_t i0 = bounds[c], i1 = bounds[c + 1];
      std::vector<Record>* out = &records_[static_cast<size_t>(c) * C];
      for (int u = c + 1; u < C; ++u) out[u].clear();
      for (size_t i = i0; i < i1; ++i) {
        p.f[i].setZero();
        if (kRot) p.torque[i].setZero();
      }
      for (size_t i = i0; i < i1; ++i) {
        const double xi0 = xs[3 * i], xi1 = xs[3 * i + 1], xi2 = xs[3 * i + 2];
        const double ri = rad[i];
        // Pass 1 over the row: which listed pairs touch. Most listed pairs are apart (about four
        // in five in a tumbler bed), so this test is written without branches: it neither
        // mispredicts nor reads the histories. A pair whose flag drops from 1 to 0 has just
        // separated and its spring is cleared, so that its next contact starts afresh.
        uint32_t nh = 0;
        const uint32_t s_end = start[i + 1];
        for (uint32_t s = start[i]; s < s_end; ++s) {
          const size_t j = cols[s];
          const double* xj = xs + 3 * j;
          const double d0 = xi0 - xj[0], d1 = xi1 - xj[1], d2 = xi2 - xj[2];
          const double rs = ri + rad[j];
          const uint32_t hit = d0 * d0 + d1 * d1 + d2 * d2 < rs * rs;
          hits[nh] = s;
          nh += hit;
          if (kRot) {
            const uint8_t was = touching[s];
            touching[s] = static_cast<uint8_t>(hit);
            if (was > hit) zeta[s].setZero();
          }
        }
        if (nh == 0) continue;
        // Pass 2: the contact law on the touching pairs only, in plain doubles (ContactKernel).
        const double vi0 = vs[3 * i], vi1 = vs[3 * i + 1], vi2 = vs[3 * i + 2];
        const double mi = mass[i];
        double wi0 = 0.0, wi1 = 0.0, wi2 = 0.0;
        if (kRot) {
          wi0 = ri * ws[3 * i];
          wi1 = ri * ws[3 * i + 1];
          wi2 = ri * ws[3 * i + 2];
        }
        double fi0 = 0.0, fi1 = 0.0, fi2 = 0.0, ti0 = 0.0, ti1 = 0.0, ti2 = 0.0;
        int target = c;  // chunk of the last j: rows are sorted, so the search rarely moves
        for (uint32_t k = 0; k < nh; ++k) {
          const uint32_t s = hits[k];
          const size_t j = cols[s];
          const double* xj = xs + 3 * j;
          const double d0 = xi0 - xj[0], d1 = xi1 - xj[1], d2 = xi2 - xj[2];
          const double rj = rad[j], mj = mass[j];
          const double dist = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2);
          // One division for both 1 / dist and m_eff = mi mj / (mi + mj).
          const double msum = mi + mj;
          const double q = 1.0 / (dist * msum);
          const double inv_dist = q * msum;
          const double m_eff = mi * mj * dist * q;
          const double nv[3] = {d0 * inv_dist, d1 * inv_dist, d2 * inv_dist};
          const double rsum = ri + rj;
          const double delta = rsum - dist;
          const double* vj = vs + 3 * j;
          double v[3] = {vi0 - vj[0], vi1 - vj[1], vi2 - vj[2]};
          if (kRot) {  // v -= (ri wi + rj wj) x n
            const double* wj = ws + 3 * j;
            const double a0 = wi0 + rj * wj[0], a1 = wi1 + rj * wj[1], a2 = wi2 + rj * wj[2];
            v[0] -= a1 * nv[2] - a2 * nv[1];
            v[1] -= a2 * nv[0] - a0 * nv[2];
            v[2] -= a0 * nv[1] - a1 * nv[0];
          }
          double f[3], ft[3];
          eval(nv, delta, m_eff, v, kRot ? zeta[s].data() : nullptr, f, ft);
          fi0 += f[0];
          fi1 += f[1];
          fi2 += f[2];
          // Torques ri (-n x ft) on i and rj (-n x ft) on j.
          double q0 = 0.0, q1 = 0.0, q2 = 0.0;
          if (kRot) {
            q0 = ft[1] * nv[2] - ft[2] * nv[1];
            q1 = ft[2] * nv[0] - ft[0] * nv[2];
            q2 = ft[0] * nv[1] - ft[1] * nv[0];
            ti0 += ri * q0;
            ti1 += ri * q1;
            ti2 += ri * q2;
          }
          if (j < i1) {
            double* fj = p.f[j].data();
            fj[0] -= f[0];
            fj[1] -= f[1];
            fj[2] -= f[2];
            if (kRot) {
              double* tj = p.torque[j].data();
              tj[0] += rj * q0;
              tj[1] += rj * q1;
              tj[2] += rj * q2;
            }
          } else {
            target = chunk_of(j, target);
            out[target].push_back(
                Record{static_cast<uint32_t>(j), {-f[0], -f[1], -f[2]}, {rj * q0, rj * q1, rj * q2}});
          }
          if (delta > max_ratio * rsum) max_ratio = delta / rsum;  // rarely true: no division
        }
        p.f[i] += Vec3(fi0, fi1, fi2);
        if (kRot) p.torque[i] += Vec3(ti0, ti1, ti2);
      }
    }
    // (implicit barrier) Reactions from earlier chunks, in chunk order, then the caller's rows.
#pragma omp for schedule(dynamic, 1)
    for (int c = 0; c < C; ++c) {
      for (int u = 0; u < c; ++u) {
        for (const Record& r : records_[static_cast<size_t>(u) * C + c]) {
          double* fj = p.f[r.j].data();
          fj[0] += r.f[0];
          fj[1] += r.f[1];
          fj[2] += r.f[2];
          if (kRot) {
            double* tj = p.torque[r.j].data();
            tj[0] += r.t[0];
            tj[1] += r.t[1];
            tj[2] += r.t[2];
          }
        }
      }
      rows_done(bounds[c], bounds[c + 1], &max_ratio);
    }
  }
  return max_ratio;
}

}  // namespace dem
