// Pair forces over the neighbour list: the loop is written once, as a template over the pair
// evaluator (HOOMD style), so the contact law is inlined into it and there is no virtual call in
// the inner loop. The loop itself knows nothing of the law beyond its inputs: the pair geometry,
// reduced mass, relative velocity at the contact point and the stored history.
//
// Threads without atomic adds, deterministic: thread t owns the contiguous rows [i0, i1) (a fixed
// split balanced by estimated work, see BalancedShare) and writes forces of particles in its own
// range straight into Particles::f; a reaction on a particle j >= i1 (only higher indices occur:
// the list is a half list with j > i) goes to the thread's private buffer. Once the lower threads'
// passes are done (a flag per thread, no barrier), each thread adds into its own range the buffers
// of the lower threads in thread order, and clears what it read. The sums therefore have a fixed
// order for a given thread count, and each buffer is touched only over the range its thread
// actually reached, which is short when the particles are sorted by cell
// (core/engine/neighbor_list.h).
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include "core/engine/contact_law.h"
#include "core/engine/flag_wait.h"
#include "core/engine/neighbor_list.h"
#include "core/engine/particles.h"
#include "core/engine/simd.h"
#include "core/engine/simd_level.h"
#include "core/engine/thread_team.h"

namespace dem {

// [begin, end) of thread t's share of the rows, balanced by estimated work (`work` is the prefix
// sum of per-row costs, NeighborList::work_) rather than by row count: the dense, immobile bottom
// of the bed has several times more touching pairs per row than the loose flowing layer, and the
// rows are sorted by cell, so an even split by rows would leave one thread waiting for the other.
// The drift (VelocityVerlet::KickDrift) splits the particles the same way, so each thread moves
// those whose forces it computes.
inline void BalancedShare(const std::vector<uint64_t>& work, size_t n, int t, int nt, size_t* begin,
                          size_t* end) {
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

  // T: double, or simd::Pack for several contacts at once.
  template <class T>
  void operator()(const T n[3], T delta, T m_eff, const T v_rel[3], T zeta[3], T f[3],
                  T f_tangential[3]) const {
    ContactKernel<kFriction>(params, n, delta, m_eff, v_rel, dt, zeta, f, f_tangential);
  }
};

// The contacts of one block, as pass 2 of PairForceCompute::Compute reads them: contact k is list
// entry entries[k] of row rows[k]; its results go to out[column * cap + k].
struct BlockContacts {
  const uint32_t* __restrict rows;
  const uint32_t* __restrict entries;
  const uint32_t* cols;
  const double *xs, *vs, *ws, *rad, *mass, *zeta;  // ws and zeta: null without friction
  uint32_t count;
  size_t cap;
  double* __restrict out;
  // Result columns of `out` (structure of arrays, so that the SIMD law writes them with plain
  // vector stores): force on i, the torque arm n x F_t, and the new tangential history.
  enum Column { kFx, kFy, kFz, kQx, kQy, kQz, kZx, kZy, kZz, kColumns };
};

// Pass 2 on a block: the contact law on c.count contacts, P's lanes at a time. Each input (both
// particles' positions, velocities, spins, radii and masses, the history) is gathered lane by lane
// into a pack; lanes past the block's last contact repeat it and their results are not
// scattered. Each lane's arithmetic is the same whatever the width, so the results are too.
// Returns the largest overlap / (r_i + r_j).
template <class P, class Evaluator>
[[gnu::always_inline]] inline double LawOnContacts(const Evaluator& eval, const BlockContacts& c) {
  using C = BlockContacts;
  constexpr bool kRot = Evaluator::kTangential;
  constexpr int L = sizeof(P) / sizeof(double);
  const size_t cap = c.cap;
  double* __restrict out = c.out;
  P ratio = simd::Splat<P>(0.0);
  for (uint32_t k0 = 0; k0 < c.count; k0 += L) {
    // The lanes' particle and entry indices, then each input gathered straight into a register
    // (simd::GatherLanes): staging the inputs in an array of doubles and loading it as packs
    // made every pack load wait for four scalar stores (a failed store-to-load forward).
    alignas(64) uint32_t ii[L], jj[L], ss[L], i3[L], j3[L], s3[L];
    for (int l = 0; l < L; ++l) {
      const uint32_t k = std::min<uint32_t>(k0 + l, c.count - 1);
      ii[l] = c.rows[k];
      ss[l] = c.entries[k];
      jj[l] = c.cols[ss[l]];
      i3[l] = 3 * ii[l];
      j3[l] = 3 * jj[l];
      s3[l] = 3 * ss[l];
    }
    using simd::GatherLanes;
    P xi[3], xj[3];
    simd::GatherVec3(c.xs, i3, xi);
    simd::GatherVec3(c.xs, j3, xj);
    const P d0 = xi[0] - xj[0], d1 = xi[1] - xj[1], d2 = xi[2] - xj[2];
    const P mi = GatherLanes<P>(c.mass, ii), mj = GatherLanes<P>(c.mass, jj);
    const P dist = simd::Sqrt(d0 * d0 + d1 * d1 + d2 * d2);
    // One division for both 1 / dist and m_eff = mi mj / (mi + mj).
    const P msum = mi + mj;
    const P q = 1.0 / (dist * msum);
    const P inv_dist = q * msum;
    const P m_eff = mi * mj * dist * q;
    const P nv[3] = {d0 * inv_dist, d1 * inv_dist, d2 * inv_dist};
    const P r_i = GatherLanes<P>(c.rad, ii), r_j = GatherLanes<P>(c.rad, jj);
    const P rsum = r_i + r_j;
    const P delta = rsum - dist;
    P vi[3], vj[3];
    simd::GatherVec3(c.vs, i3, vi);
    simd::GatherVec3(c.vs, j3, vj);
    P v[3] = {vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]};
    P z[3] = {simd::Splat<P>(0.0), simd::Splat<P>(0.0), simd::Splat<P>(0.0)};
    if (kRot) {  // v -= (ri wi + rj wj) x n
      P a[3], wi[3], wj[3];
      simd::GatherVec3(c.ws, i3, wi);
      simd::GatherVec3(c.ws, j3, wj);
      simd::GatherVec3(c.zeta, s3, z);
      for (int e = 0; e < 3; ++e) a[e] = r_i * wi[e] + r_j * wj[e];
      v[0] -= a[1] * nv[2] - a[2] * nv[1];
      v[1] -= a[2] * nv[0] - a[0] * nv[2];
      v[2] -= a[0] * nv[1] - a[1] * nv[0];
    }
    P f[3], ft[3];
    eval(nv, delta, m_eff, v, z, f, ft);
    simd::Store(out + C::kFx * cap + k0, f[0]);
    simd::Store(out + C::kFy * cap + k0, f[1]);
    simd::Store(out + C::kFz * cap + k0, f[2]);
    if (kRot) {  // -n x ft: times ri the torque on i, times rj that on j
      simd::Store(out + C::kQx * cap + k0, ft[1] * nv[2] - ft[2] * nv[1]);
      simd::Store(out + C::kQy * cap + k0, ft[2] * nv[0] - ft[0] * nv[2]);
      simd::Store(out + C::kQz * cap + k0, ft[0] * nv[1] - ft[1] * nv[0]);
      simd::Store(out + C::kZx * cap + k0, z[0]);
      simd::Store(out + C::kZy * cap + k0, z[1]);
      simd::Store(out + C::kZz * cap + k0, z[2]);
    }
    const P r = delta / rsum;
    ratio = simd::Select(r > ratio, r, ratio);
  }
  return simd::MaxLane(ratio);
}

#if defined(DEM_HAVE_AVX512)
// The 8-lane instance, compiled for AVX-512 whatever the build's level: `flatten` inlines the law
// and its helpers into it, so all of its code carries the target, and it is called only where
// Avx512Supported().
template <class Evaluator>
[[gnu::flatten]] DEM_TARGET_AVX512 double LawOnContactsWide(const Evaluator& eval,
                                                            const BlockContacts& c) {
  return LawOnContacts<simd::WidePack>(eval, c);
}
#endif

class PairForceCompute {
 public:
  // The width of pass 2 (ResolveSimdLevel decides what runs; kAvx2 until set).
  void SetSimdLevel(SimdLevel level) { wide_ = ResolveSimdLevel(level) == SimdLevel::kAvx512; }
  SimdLevel simd_level() const { return wide_ ? SimdLevel::kAvx512 : SimdLevel::kAvx2; }

  // Sets p.f and p.torque to the pair forces (the previous values are discarded) and returns the
  // largest overlap / (r_i + r_j) among touching pairs, on the threads of `team`. Then, still
  // inside the team's task and as soon as the pair forces of some of its rows are complete, each
  // share calls `rows_done(begin, end, share, &max_ratio)` on them, twice (two ranges that together
  // cover its rows): the caller adds there what only touches those particles (wall contacts, the
  // closing half kick, the next step's drift) while they are in cache, without another fork and
  // join.
  template <class Evaluator, class RowsDone>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, ThreadTeam& team,
                 RowsDone&& rows_done);
  template <class Evaluator>
  double Compute(const Evaluator& eval, NeighborList& list, Particles& p, ThreadTeam& team) {
    return Compute(eval, list, p, team, [](size_t, size_t, int, double*) {});
  }

  // Rows per block of the three-pass loop: small enough that a block's contacts and their results
  // stay in L1, large enough (about 50 contacts) to fill the SIMD lanes and hide the latency of the
  // square roots and divisions.
  static constexpr size_t kBlockRows = 64;

 private:
  // Touching pairs of one block: row i and list entry s of each.
  struct Contacts {
    std::vector<uint32_t> row, entry;
    uint32_t count = 0;
    void Reserve(size_t listed) {
      if (listed + 64 > row.size()) {  // room for the last, partly filled pack
        row.resize(listed + 64);
        entry.resize(listed + 64);
      }
    }
  };
  struct Buffer {
    std::vector<Vec3> f, torque;
    size_t hi = 0;            // one past the highest index written
    Contacts blocks[2];       // the block being tested and the one being evaluated
    std::vector<double> out;  // kColumns x capacity: results of the block being evaluated
    size_t capacity = 0;
    void ReserveOut(size_t contacts) {
      if (contacts + 64 <= capacity) return;
      capacity = contacts + 64;
      out.resize(BlockContacts::kColumns * capacity);
    }
  };
  std::vector<Buffer> buffers_;
  // done_[t].epoch == epoch once thread t's pass of the current call is complete (its forces and
  // buffer written). One cache line each, so that a thread's store does not evict the others'.
  // 32 bits so that std::atomic::wait sleeps on the flag itself (core/engine/flag_wait.h); the
  // epoch skips 0 when it wraps, so a fresh flag never reads as done.
  struct alignas(64) Flag {
    std::atomic<uint32_t> epoch{0};
    Flag() = default;
    Flag(const Flag&) {}  // a copied World starts with fresh flags
    Flag& operator=(const Flag&) { return *this; }
  };
  std::vector<Flag> done_;
  uint32_t epoch_ = 0;
  bool wide_ = false;  // pass 2 on simd::WidePack (AVX-512)
};

// Each thread walks its rows in blocks of kBlockRows, three passes per block:
//  1. which listed pairs touch. Most listed pairs are apart (about four in five in a tumbler bed),
//     so this test is branch-free: the touching ones are appended to the block's contact list by
//     always writing and advancing the end by 0 or 1, and it never reads the histories. A pair
//     whose flag drops from 1 to 0 has just separated and its spring is cleared, so that its next
//     contact starts afresh.
//  2. the contact law on the block's contacts (LawOnContacts), four at a time with AVX2 and eight
//     with AVX-512 (core/engine/simd_level.h): each lane's inputs are gathered, then the law runs
//     once on packs of doubles (core/engine/simd.h), with selects where a scalar law would branch,
//     and writes the block's result columns. Contacts of different rows overlap here, where a loop
//     per row would wait on each row's one or two chains of square roots and divisions and
//     mispredict whether a contact slides.
//  3. the scatter of the results into forces, torques and histories, in contact order (so in a
//     fixed order for a given thread count), scalar because two contacts of a block may share a
//     particle.
// Passes 2 and 3 of a block run after pass 1 of the next one, and pass 1 prefetches what passes 2
// and 3 will read of each contact's partner j: on a large bed j lies a cell slab away in memory,
// out of cache, and the velocities, spins, forces and torques of j are four separate arrays. The
// two blocks' entries are disjoint, so the order of their passes does not matter.
template <class Evaluator, class RowsDone>
double PairForceCompute::Compute(const Evaluator& eval, NeighborList& list, Particles& p,
                                 ThreadTeam& team, RowsDone&& rows_done) {
  constexpr bool kRot = Evaluator::kTangential;
  const int threads = team.size();
  const size_t n = p.size();
  // Private buffers (threads > 1 only), kept zero between calls: the reduction clears what it
  // reads.
  if (buffers_.size() != static_cast<size_t>(threads)) {
    buffers_.assign(threads, Buffer());
    done_ = std::vector<Flag>(threads);
  }
  if (++epoch_ == 0) epoch_ = 1;
  const uint32_t epoch = epoch_;
  if (threads > 1) {
    for (Buffer& b : buffers_) {
      if (b.f.size() != n) b.f.assign(n, Vec3::Zero());
      if (kRot && b.torque.size() != n) b.torque.assign(n, Vec3::Zero());
    }
  }
  const uint32_t* const start = list.start_.data();
  const uint32_t* const cols = list.j_.data();
  double* const zeta = kRot ? Flat(list.zeta_) : nullptr;
  uint8_t* const touching = kRot ? list.touching_.data() : nullptr;
  const double* const xs = Flat(p.x);
  const double* const rad = p.radius.data();
  const double* vs = Flat(p.v);
  const double* ws = Flat(p.w);
  const double* mass = p.mass.data();
  double* fs = Flat(p.f);
  double* ts = Flat(p.torque);
  std::vector<double> ratios(threads, 0.0);  // each thread's largest overlap ratio

  team.Run([&](const int t, const int nt) {
    double max_ratio = 0.0;
    size_t i0, i1;
    BalancedShare(list.work_, n, t, nt, &i0, &i1);
    Buffer& buf = buffers_[t];
    for (size_t i = i0; i < i1; ++i) {
      p.f[i].setZero();
      if (kRot) p.torque[i].setZero();
    }
    double* bf = threads > 1 ? Flat(buf.f) : nullptr;
    double* bt = threads > 1 && kRot ? Flat(buf.torque) : nullptr;
    size_t hi = i1;
    // Pass 1 on rows [b0, b1) into `c`, and prefetches for passes 2 and 3.
    auto test_block = [&](size_t b0, size_t b1, Contacts& c) {
      // Local copies of the captured arrays: a byte store (the touching flags) may alias any
      // object, so through the closure the compiler reloaded every one of these pointers after
      // each flag it wrote.
      const double* const x = xs;
      const double* const r = rad;
      const uint32_t* const row_start = start;
      const uint32_t* const col = cols;
      uint8_t* const flag = touching;
      double* const hist = zeta;
      c.Reserve(row_start[b1] - row_start[b0]);
      uint32_t* __restrict rows = c.row.data();
      uint32_t* __restrict entries = c.entry.data();
      uint32_t nc = 0;
      for (size_t i = b0; i < b1; ++i) {
        const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2];
        const double ri = r[i];
        const uint32_t s_end = row_start[i + 1];
        for (uint32_t s = row_start[i]; s < s_end; ++s) {
          const size_t j = col[s];
          const double* xj = x + 3 * j;
          const double d0 = xi0 - xj[0], d1 = xi1 - xj[1], d2 = xi2 - xj[2];
          const double rs = ri + r[j];
          const uint32_t hit = d0 * d0 + d1 * d1 + d2 * d2 < rs * rs;
          rows[nc] = static_cast<uint32_t>(i);
          entries[nc] = s;
          nc += hit;
          if (kRot) {
            const uint8_t was = flag[s];
            flag[s] = static_cast<uint8_t>(hit);
            if (was > hit) hist[3 * s] = hist[3 * s + 1] = hist[3 * s + 2] = 0.0;
          }
        }
      }
      c.count = nc;
      for (uint32_t k = 0; k < nc; ++k) {
        const size_t j = col[entries[k]];
        __builtin_prefetch(vs + 3 * j);
        __builtin_prefetch(mass + j);
        __builtin_prefetch((j < i1 ? fs : bf) + 3 * j, 1);
        if (kRot) {
          __builtin_prefetch(ws + 3 * j);
          __builtin_prefetch((j < i1 ? ts : bt) + 3 * j, 1);
        }
      }
    };
    // Passes 2 and 3 on the contacts `c`.
    auto evaluate_block = [&](const Contacts& c) {
      const uint32_t nc = c.count;
      const uint32_t* __restrict rows = c.row.data();
      const uint32_t* __restrict entries = c.entry.data();
      buf.ReserveOut(nc);
      // Pass 2: the law, at the SIMD width chosen at construction (core/engine/simd_level.h).
      const size_t cap = buf.capacity;
      double* __restrict out = buf.out.data();
      using C = BlockContacts;
      const BlockContacts bc{rows, entries, cols, xs, vs, ws, rad, mass, zeta, nc, cap, out};
#if defined(DEM_HAVE_AVX512)
      const double ratio =
          wide_ ? LawOnContactsWide(eval, bc) : LawOnContacts<simd::Pack>(eval, bc);
#else
      const double ratio = LawOnContacts<simd::Pack>(eval, bc);
#endif
      max_ratio = std::max(max_ratio, ratio);
      // Pass 3.
      for (uint32_t k = 0; k < nc; ++k) {
        const size_t i = rows[k];
        const size_t s = entries[k];
        const size_t j = cols[s];
        const double f0 = out[C::kFx * cap + k], f1 = out[C::kFy * cap + k],
                     f2 = out[C::kFz * cap + k];
        fs[3 * i] += f0;
        fs[3 * i + 1] += f1;
        fs[3 * i + 2] += f2;
        const bool own = j < i1;
        if (!own) hi = std::max(hi, j + 1);
        double* fj = (own ? fs : bf) + 3 * j;
        fj[0] -= f0;
        fj[1] -= f1;
        fj[2] -= f2;
        if (kRot) {
          const double q0 = out[C::kQx * cap + k], q1 = out[C::kQy * cap + k],
                       q2 = out[C::kQz * cap + k];
          const double ri = rad[i], rj = rad[j];
          ts[3 * i] += ri * q0;
          ts[3 * i + 1] += ri * q1;
          ts[3 * i + 2] += ri * q2;
          double* tj = (own ? ts : bt) + 3 * j;
          tj[0] += rj * q0;
          tj[1] += rj * q1;
          tj[2] += rj * q2;
          zeta[3 * s] = out[C::kZx * cap + k];
          zeta[3 * s + 1] = out[C::kZy * cap + k];
          zeta[3 * s + 2] = out[C::kZz * cap + k];
        }
      }
    };
    int h = 0;
    bool pending = false;  // blocks[h ^ 1] holds contacts still to evaluate
    for (size_t b0 = i0; b0 < i1 || pending; b0 += kBlockRows) {
      const bool more = b0 < i1;
      if (more) test_block(b0, std::min(i1, b0 + kBlockRows), buf.blocks[h]);
      if (pending) evaluate_block(buf.blocks[h ^ 1]);
      pending = more && buf.blocks[h].count > 0;
      h ^= 1;
    }
    buf.hi = hi;
    // Rows from `split` on receive no reactions from lower threads (NeighborList::reach_): finish
    // them at once. Then wait for the lower threads' passes only (not a barrier: a thread never
    // waits for higher ones, nor for any thread's walls), add their reactions in thread order, and
    // finish the rest. Lower threads read positions and velocities only below `split`, so the kick
    // of the rows above it cannot race with them.
    const size_t split = std::clamp<size_t>(list.reach_[i0], i0, i1);
    // Only higher threads wait for t's flag, so the last thread has none to publish. A wait spins
    // briefly, yields, then sleeps (AwaitFlag): a waiter must not hold a core that the thread it
    // waits for needs.
    if (t + 1 < nt) {
      PublishFlag(done_[t].epoch, epoch);
    } else {
      done_[t].epoch.store(epoch, std::memory_order_release);
    }
    rows_done(split, i1, t, &max_ratio);
    for (int u = 0; u < t; ++u) {
      AwaitFlag(done_[u].epoch, epoch);
      Buffer& b = buffers_[u];
      const size_t end = std::min(split, b.hi);
      for (size_t k = i0; k < end; ++k) {
        p.f[k] += b.f[k];
        b.f[k].setZero();
        if (kRot) {
          p.torque[k] += b.torque[k];
          b.torque[k].setZero();
        }
      }
    }
    rows_done(i0, split, t, &max_ratio);
    ratios[t] = max_ratio;
  });
  return *std::max_element(ratios.begin(), ratios.end());
}

}  // namespace dem
