// Pair forces over the neighbour list: the loop is written once, as a template over the pair
// evaluator (HOOMD style), so the contact law is inlined into it and there is no virtual call in the
// inner loop. The loop itself knows nothing of the law beyond its inputs: the pair geometry, reduced
// mass, relative velocity at the contact point and the stored history.
//
// Threads without atomics, deterministic: thread t owns the contiguous rows [i0, i1) (a fixed split
// balanced by pair count, see BalancedShare)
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

// [begin, end) of thread t's static share of n items.
inline void StaticShare(size_t n, int t, int nt, size_t* begin, size_t* end) {
  *begin = n * static_cast<size_t>(t) / static_cast<size_t>(nt);
  *end = n * static_cast<size_t>(t + 1) / static_cast<size_t>(nt);
}

// [begin, end) of thread t's share of the rows of a CSR list, balanced by work (one unit per row
// plus one per entry) rather than by row count: the dense bottom of the bed has more contacts per
// particle than the loose flowing layer, and the rows are sorted by height.
inline void BalancedShare(const std::vector<uint32_t>& start, size_t n, int t, int nt,
                          size_t* begin, size_t* end) {
  auto first_at = [&](int k) -> size_t {
    if (k <= 0) return 0;
    if (k >= nt) return n;
    const double target = static_cast<double>(start[n] + n) * k / nt;
    size_t lo = 0, hi = n;  // smallest i with start[i] + i >= target
    while (lo < hi) {
      const size_t mid = (lo + hi) / 2;
      if (static_cast<double>(start[mid] + mid) < target) {
        lo = mid + 1;
      } else {
        hi = mid;
      }
    }
    return lo;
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

  Vec3 operator()(const Vec3& n, double delta, double m_eff, const Vec3& v_rel, Vec3* zeta,
                  Vec3* f_tangential) const {
    return ContactForce<kFriction>(params, n, delta, m_eff, v_rel, dt, zeta, f_tangential);
  }
};

class PairForceCompute {
 public:
  // Sets p.f and p.torque to the pair forces (the previous values are discarded) and returns the
  // largest overlap / (r_i + r_j) among touching pairs.
  template <class Evaluator>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, int threads);

 private:
  struct Buffer {
    std::vector<Vec3> f, torque;
    size_t hi = 0;  // one past the highest index written
  };
  std::vector<Buffer> buffers_;
};

template <class Evaluator>
double PairForceCompute::Compute(const Evaluator& eval, NeighborList& list, Particles& p,
                                 int threads) {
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
  double max_ratio = 0.0;

#pragma omp parallel num_threads(threads) if (threads > 1) reduction(max : max_ratio)
  {
    const int t = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    size_t i0, i1;
    BalancedShare(list.start_, n, t, nt, &i0, &i1);
    Buffer& buf = buffers_[t];
    for (size_t i = i0; i < i1; ++i) {
      p.f[i].setZero();
      if (kRot) p.torque[i].setZero();
    }
    size_t hi = i1;
    for (size_t i = i0; i < i1; ++i) {
      const Vec3 xi = p.x[i];
      const Vec3 vi = p.v[i];
      const double ri = p.radius[i];
      const double mi = p.mass[i];
      Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
      Vec3 wi_r;
      if (kRot) wi_r = ri * p.w[i];
      for (uint32_t s = start[i]; s < start[i + 1]; ++s) {
        const uint32_t j = cols[s];
        const Vec3 d = xi - p.x[j];
        const double rsum = ri + p.radius[j];
        const double d2 = d.squaredNorm();
        if (d2 >= rsum * rsum) {
          // Separated: the next contact starts a fresh spring. Test before writing, so that the
          // many listed-but-apart pairs cost a read, not a store.
          if (kRot && !zeta[s].isZero(0.0)) zeta[s].setZero();
          continue;
        }
        const double inv_dist = 1.0 / std::sqrt(d2);
        const Vec3 nv = d * inv_dist;
        const double delta = rsum - d2 * inv_dist;
        const double mj = p.mass[j];
        const double m_eff = mi * mj / (mi + mj);
        Vec3 v_rel = vi - p.v[j];
        if (kRot) v_rel -= (wi_r + p.radius[j] * p.w[j]).cross(nv);
        Vec3 ft;
        const Vec3 f = eval(nv, delta, m_eff, v_rel, kRot ? &zeta[s] : nullptr, &ft);
        fi += f;
        const bool own = j < i1;
        if (!own) hi = std::max(hi, static_cast<size_t>(j) + 1);
        (own ? p.f[j] : buf.f[j]) -= f;
        if (kRot) {
          const Vec3 tq = -nv.cross(ft);
          ti += ri * tq;
          (own ? p.torque[j] : buf.torque[j]) += p.radius[j] * tq;
        }
        max_ratio = std::max(max_ratio, delta / rsum);
      }
      p.f[i] += fi;
      if (kRot) p.torque[i] += ti;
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
  }
  return max_ratio;
}

}  // namespace dem
