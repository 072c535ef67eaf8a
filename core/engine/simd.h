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
inline double MaxLane(Pack x) {
  double m = x[0];
  for (int l = 1; l < kLanes; ++l) m = x[l] > m ? x[l] : m;
  return m;
}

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
DEM_TARGET_AVX512 inline double MaxLane(WidePack x) {
  double m = x[0];
  for (int l = 1; l < kWideLanes; ++l) m = x[l] > m ? x[l] : m;
  return m;
}
#endif

}  // namespace dem::simd
