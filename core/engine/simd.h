// Packs of doubles for the pair loop's contact law (core/engine/force_compute.h): the law is
// written once as a template over its number type (core/engine/contact_law.h), and instantiated
// both for `double` (walls, tests, the reference) and for Pack, a GCC vector of kLanes doubles that
// the compiler maps onto AVX2 (4 lanes, x86-64-v3 builds) or SSE2 (2 lanes, baseline x86-64).
// Arithmetic between a Pack and a double broadcasts the double; a comparison gives a lane mask, and
// Select picks per lane, which is how the law's two cases (sliding or sticking, a zero history)
// stay free of branches.
#pragma once

#include <cmath>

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

inline Pack Load(const double* p) {
  Pack r;
  __builtin_memcpy(&r, p, sizeof(r));
  return r;
}
inline void Store(double* p, Pack x) { __builtin_memcpy(p, &x, sizeof(x)); }
inline double MaxLane(Pack x) {
  double m = x[0];
  for (int l = 1; l < kLanes; ++l) m = x[l] > m ? x[l] : m;
  return m;
}

}  // namespace dem::simd
