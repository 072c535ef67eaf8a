// Packs of doubles for the pair loop's contact law (core/engine/force_compute.h): the law is
// written once as a template over its number type (core/engine/contact_law.h), and instantiated
// both for `double` (walls, tests, the reference) and for Pack, a GCC vector of kLanes doubles that
// the compiler maps onto AVX2 (4 lanes, x86-64-v3 builds) or SSE2 (2 lanes, baseline x86-64).
// Arithmetic between a Pack and a double broadcasts the double; a comparison gives a lane mask, and
// Select picks per lane, which is how the law's two cases (sliding or sticking, a zero history)
// stay free of branches.
//
// x86-64-v3 builds also carry WidePack, 8 lanes for AVX-512 (x86-64-v4), used only by code marked
// DEM_TARGET_AVX512 and only when the CPU has it (core/engine/simd_level.h): one binary serves both
// kinds of machine. Every function on a WidePack carries the same target, so that no AVX-512
// instruction can end up in code that a v3 machine runs.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

#if defined(__AVX2__) || defined(__SSE2__)
#include <immintrin.h>
#endif

namespace dem::simd {

#if defined(__AVX2__)
inline constexpr int kLanes = 4;
#else
inline constexpr int kLanes = 2;
#endif
using Pack = double __attribute__((vector_size(kLanes * sizeof(double))));

// Scalar versions, so that the same law compiles for one contact.
inline double Sqrt(double x) { return std::sqrt(x); }
inline double Abs(double x) { return std::abs(x); }
inline double Select(bool m, double a, double b) { return m ? a : b; }
template <class T>
inline T Splat(double x);
template <>
inline double Splat<double>(double x) {
  return x;
}

inline Pack Sqrt(Pack x) {
#if defined(__AVX2__)
  return _mm256_sqrt_pd(x);
#elif defined(__SSE2__)
  return _mm_sqrt_pd(x);
#else
  Pack r;
  for (int l = 0; l < kLanes; ++l) r[l] = std::sqrt(x[l]);
  return r;
#endif
}
inline Pack Abs(Pack x) { return x < 0.0 ? -x : x; }
template <class Mask>
inline Pack Select(Mask m, Pack a, Pack b) {
  return m ? a : b;
}
template <>
inline Pack Splat<Pack>(double x) {
  return Pack{} + x;
}

template <class P = Pack>
inline P Load(const double* p) {
  P r;
  __builtin_memcpy(&r, p, sizeof(r));
  return r;
}
// P's lanes from base[idx[0]], base[idx[1]], ...: built in registers (loads and inserts), so that
// a pack made of scattered doubles is not stored lane by lane and then reloaded whole.
template <class P, size_t... Ls>
[[gnu::always_inline]] inline P GatherLanesImpl(const double* base, const uint32_t* idx,
                                                std::index_sequence<Ls...>) {
  return P{base[idx[Ls]]...};
}
template <class P>
[[gnu::always_inline]] inline P GatherLanes(const double* base, const uint32_t* idx) {
  return GatherLanesImpl<P>(base, idx, std::make_index_sequence<sizeof(P) / sizeof(double)>());
}
inline void Store(double* p, Pack x) { __builtin_memcpy(p, &x, sizeof(x)); }
// The Vec3s at base + idx[l] (idx: each lane's first double), by axis: lane l of out[e] is
// base[idx[l] + e]. The same values as three GatherLanes, which is what it does without AVX2; the
// overloads below for Pack and WidePack (called without a template argument) load rows.
template <class P>
[[gnu::always_inline]] inline void GatherVec3(const double* base, const uint32_t* idx, P out[3]) {
  for (int e = 0; e < 3; ++e) out[e] = GatherLanes<P>(base + e, idx);
}
#if defined(__AVX2__)
// One load per Vec3, (x y z 0): masked, since the fourth double may lie past the array's end.
[[gnu::always_inline]] inline Pack LoadVec3(const double* p) {
  return _mm256_maskload_pd(p, _mm256_setr_epi64x(-1, -1, -1, 0));
}
// Four (x y z .) rows to (x0 x1 x2 x3), (y0 ..), (z0 ..).
[[gnu::always_inline]] inline void AxesOfRows(Pack r0, Pack r1, Pack r2, Pack r3, Pack out[3]) {
  const Pack xz01 = _mm256_unpacklo_pd(r0, r1), y01 = _mm256_unpackhi_pd(r0, r1);
  const Pack xz23 = _mm256_unpacklo_pd(r2, r3), y23 = _mm256_unpackhi_pd(r2, r3);
  out[0] = _mm256_permute2f128_pd(xz01, xz23, 0x20);
  out[1] = _mm256_permute2f128_pd(y01, y23, 0x20);
  out[2] = _mm256_permute2f128_pd(xz01, xz23, 0x31);
}
// Four lanes: four loads and seven shuffles instead of twelve loads and nine inserts: the pair
// loop's law gathers seven Vec3s per contact (bench/RESULTS.md, "Gathers by rows").
[[gnu::always_inline]] inline void GatherVec3(const double* base, const uint32_t* idx,
                                              Pack out[3]) {
  AxesOfRows(LoadVec3(base + idx[0]), LoadVec3(base + idx[1]), LoadVec3(base + idx[2]),
             LoadVec3(base + idx[3]), out);
}
#endif
inline double MaxLane(Pack x) {
  double m = x[0];
  for (int l = 1; l < kLanes; ++l) m = x[l] > m ? x[l] : m;
  return m;
}

#if defined(__AVX2__) && defined(__FMA__)
// Four particles' Vec3s are twelve contiguous doubles, three packs: a = (x0 y0 z0 x1),
// b = (y1 z1 x2 y2), c = (z2 x3 y3 z3). The integrator works on these packs as they lie in memory
// (every component gets the same arithmetic), and needs only a per-particle value spread to match
// and, for |x - x_ref|^2, the components gathered by axis.
#define DEM_HAVE_VEC3X4 1
// s = (s0 s1 s2 s3), one value per particle, spread over the components of the three packs:
// (s0 s0 s0 s1), (s1 s1 s2 s2), (s2 s3 s3 s3).
inline void SpreadOverVec3x4(Pack s, Pack out[3]) {
  out[0] = _mm256_permute4x64_pd(s, 0x40);
  out[1] = _mm256_permute4x64_pd(s, 0xA5);
  out[2] = _mm256_permute4x64_pd(s, 0xFE);
}
// The three packs of four Vec3s regrouped by axis: (x0 x1 x2 x3), (y0 ..), (z0 ..).
inline void AxesOfVec3x4(Pack a, Pack b, Pack c, Pack axis[3]) {
  // x = (a0 a3 b2 c1), y = (a1 b0 b3 c2), z = (a2 b1 c0 c3): two blends put each axis's lanes in
  // one pack, a permute orders them.
  axis[0] = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(a, b, 0x4), c, 0x2), 0x6C);
  axis[1] = _mm256_permute_pd(_mm256_blend_pd(_mm256_blend_pd(a, b, 0x9), c, 0x4), 0x5);
  axis[2] = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(a, b, 0x2), c, 0x9), 0xC6);
}
// The larger of each lane, a lane of m where x is NaN (as std::max(m, x)).
inline Pack MaxOrKeep(Pack m, Pack x) { return _mm256_max_pd(x, m); }
#endif

// GCC only: the 8-lane law is a template shared with the 4-lane one, inlined into one function
// with the AVX-512 target (LawOnContactsWide, core/engine/force_compute.h). Clang checks the
// vector ABI of each call before inlining and rejects that; a clang build (the fuzz targets) runs
// 4 lanes.
#if defined(DEM_ISA_X86_64_V3) && defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define DEM_HAVE_AVX512 1
// The x86-64-v4 feature set (GCC's and clang's names).
#define DEM_TARGET_AVX512 __attribute__((target("avx512f,avx512dq,avx512vl,avx512bw,avx512cd")))
inline constexpr int kWideLanes = 8;
using WidePack = double __attribute__((vector_size(kWideLanes * sizeof(double))));

// The masked form with x as its pass-through: GCC 12 warns of the unmasked one's undefined source.
DEM_TARGET_AVX512 inline WidePack Sqrt(WidePack x) { return _mm512_mask_sqrt_pd(x, 0xff, x); }
DEM_TARGET_AVX512 inline WidePack Abs(WidePack x) { return x < 0.0 ? -x : x; }
template <class Mask>
DEM_TARGET_AVX512 inline WidePack Select(Mask m, WidePack a, WidePack b) {
  return m ? a : b;
}
template <>
DEM_TARGET_AVX512 inline WidePack Splat<WidePack>(double x) {
  return WidePack{} + x;
}
template <>
DEM_TARGET_AVX512 inline WidePack Load<WidePack>(const double* p) {
  WidePack r;
  __builtin_memcpy(&r, p, sizeof(r));
  return r;
}
DEM_TARGET_AVX512 inline void Store(double* p, WidePack x) { __builtin_memcpy(p, &x, sizeof(x)); }
// Eight lanes as two halves of four (GatherVec3<Pack>), each row with AVX-512's masked load.
DEM_TARGET_AVX512 inline Pack LoadVec3Wide(const double* p) {
  return _mm256_maskz_loadu_pd(0x7, p);
}
// (Not always_inline: LawOnContactsWide's `flatten` inlines it, into code with its target.)
DEM_TARGET_AVX512 inline void GatherVec3(const double* base, const uint32_t* idx, WidePack out[3]) {
  Pack lo[3], hi[3];
  AxesOfRows(LoadVec3Wide(base + idx[0]), LoadVec3Wide(base + idx[1]), LoadVec3Wide(base + idx[2]),
             LoadVec3Wide(base + idx[3]), lo);
  AxesOfRows(LoadVec3Wide(base + idx[4]), LoadVec3Wide(base + idx[5]), LoadVec3Wide(base + idx[6]),
             LoadVec3Wide(base + idx[7]), hi);
  for (int e = 0; e < 3; ++e)
    out[e] = __builtin_shufflevector(lo[e], hi[e], 0, 1, 2, 3, 4, 5, 6, 7);
}
DEM_TARGET_AVX512 inline double MaxLane(WidePack x) {
  double m = x[0];
  for (int l = 1; l < kWideLanes; ++l) m = x[l] > m ? x[l] : m;
  return m;
}
#endif

}  // namespace dem::simd
