// Pair forces over the neighbour list: the loop is written once, as a template over the pair
// evaluator (HOOMD style), so the contact law is inlined into it and there is no virtual call in the
// inner loop. The loop itself knows nothing of the law beyond its inputs: the pair geometry, reduced
// mass, relative velocity at the contact point and the stored history.
//
// Threads without atomics, deterministic: thread t owns the contiguous rows [i0, i1) (a fixed split
// balanced by estimated work, see BalancedShare)
// and writes forces of particles in its own range straight into Particles::f; a reaction on a particle
// j >= i1 (only higher indices occur: the list is a half list with j > i) goes to the thread's private
// buffer. After a barrier, each thread adds into its own range the buffers of the lower threads in
// thread order, and clears what it read. The sums therefore have a fixed order for a given thread
// count, and each buffer is touched only over the range its thread actually reached, which is short
// when the particles are sorted by cell (core/neighbor_list.h).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <omp.h>

#include "core/contact_law.h"
#include "core/neighbor_list.h"
#include "core/particles.h"

namespace dem {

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
  // Sets p.f and p.torque to the pair forces (the previous values are discarded) and returns the
  // largest overlap / (r_i + r_j) among touching pairs. Then, still inside the parallel region and
  // once the pair forces of its rows are complete, each thread calls
  // `rows_done(begin, end, &max_ratio)` on its own rows [begin, end): the caller adds there what
  // only touches those particles (wall contacts, the closing half kick) while they are in cache,
  // without another fork and join.
  template <class Evaluator, class RowsDone>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, int threads,
                 RowsDone&& rows_done);
  template <class Evaluator>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, int threads) {
    return Compute(eval, list, p, threads, [](size_t, size_t, double*) {});
  }

 private:
  struct Buffer {
    std::vector<Vec3> f, torque;
    size_t hi = 0;               // one past the highest index written
    std::vector<uint32_t> hits;  // list entries of the current row that touch
  };
  std::vector<Buffer> buffers_;
};

template <class Evaluator, class RowsDone>
double PairForceCompute::Compute(const Evaluator& eval, NeighborList& list, Particles& p,
                                 int threads, RowsDone&& rows_done) {
  constexpr bool kRot = Evaluator::kTangential;
  const size_t n = p.size();
  // Private buffers (threads > 1 only), kept zero between calls: the reduction clears what it reads.
  if (buffers_.size() != static_cast<size_t>(threads)) buffers_.assign(threads, Buffer());
  if (threads > 1) {
    for (Buffer& b : buffers_) {
      if (b.f.size() != n) b.f.assign(n, Vec3::Zero());
      if (kRot && b.torque.size() != n) b.torque.assign(n, Vec3::Zero());
    }
  }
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
    const int t = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    size_t i0, i1;
    BalancedShare(list.work_, n, t, nt, &i0, &i1);
    Buffer& buf = buffers_[t];
    if (buf.hits.size() < scratch) buf.hits.resize(scratch);
    uint32_t* hits = buf.hits.data();
    for (size_t i = i0; i < i1; ++i) {
      p.f[i].setZero();
      if (kRot) p.torque[i].setZero();
    }
    size_t hi = i1;
    for (size_t i = i0; i < i1; ++i) {
      const double xi0 = xs[3 * i], xi1 = xs[3 * i + 1], xi2 = xs[3 * i + 2];
      const double ri = rad[i];
      // Pass 1 over the row: which listed pairs touch. Most listed pairs are apart (about four in
      // five in a tumbler bed), so this test is written without branches: it neither mispredicts
      // nor reads the histories. A pair whose flag drops from 1 to 0 has just separated and its
      // spring is cleared, so that its next contact starts afresh.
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
      // Pass 2: the contact law on the touching pairs only, in plain doubles (see ContactKernel).
      const double vi0 = vs[3 * i], vi1 = vs[3 * i + 1], vi2 = vs[3 * i + 2];
      const double mi = mass[i];
      double wi0 = 0.0, wi1 = 0.0, wi2 = 0.0;
      if (kRot) {
        wi0 = ri * ws[3 * i];
        wi1 = ri * ws[3 * i + 1];
        wi2 = ri * ws[3 * i + 2];
      }
      double fi0 = 0.0, fi1 = 0.0, fi2 = 0.0, ti0 = 0.0, ti1 = 0.0, ti2 = 0.0;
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
        const bool own = j < i1;
        if (!own) hi = std::max(hi, j + 1);
        double* fj = (own ? p.f[j] : buf.f[j]).data();
        fj[0] -= f[0];
        fj[1] -= f[1];
        fj[2] -= f[2];
        if (kRot) {  // torques ri (-n x ft) on i and rj (-n x ft) on j
          const double q0 = ft[1] * nv[2] - ft[2] * nv[1], q1 = ft[2] * nv[0] - ft[0] * nv[2],
                       q2 = ft[0] * nv[1] - ft[1] * nv[0];
          ti0 += ri * q0;
          ti1 += ri * q1;
          ti2 += ri * q2;
          double* tj = (own ? p.torque[j] : buf.torque[j]).data();
          tj[0] += rj * q0;
          tj[1] += rj * q1;
          tj[2] += rj * q2;
        }
        if (delta > max_ratio * rsum) max_ratio = delta / rsum;  // rarely true: no division
      }
      p.f[i] += Vec3(fi0, fi1, fi2);
      if (kRot) p.torque[i] += Vec3(ti0, ti1, ti2);
    }
    buf.hi = hi;
#pragma omp barrier
    // Lower threads' reactions on my range, in thread order.
    for (int u = 0; u < t; ++u) {
      Buffer& b = buffers_[u];
      const size_t end = std::min(i1, b.hi);
      for (size_t k = i0; k < end; ++k) {
        p.f[k] += b.f[k];
        b.f[k].setZero();
        if (kRot) {
          p.torque[k] += b.torque[k];
          b.torque[k].setZero();
        }
      }
    }
    rows_done(i0, i1, &max_ratio);
  }
  return max_ratio;
}

}  // namespace dem
