// Which SIMD width the pair loop's contact law runs at (issue 19 item 3). An x86-64-v3 build
// carries two versions of that law: 4 lanes (AVX2, every v3 CPU) and 8 lanes (AVX-512, v4 CPUs),
// the latter compiled with a function target attribute and run only when the CPU and the OS
// support it. Both evaluate each contact with the same operations in the same order, and the
// scatter of the results does not depend on the width, so a job gives the same bits at either
// level (tests/core/simd_level_test.cc); the level is still recorded in each result's provenance.
#pragma once

#include <string_view>

namespace dem {

enum class SimdLevel {
  kAuto,    // the widest that this CPU supports, unless DEM_SIMD caps it (DefaultSimdLevel)
  kAvx2,    // 4 lanes (2 on a baseline x86-64 build, which has SSE2 only)
  kAvx512,  // 8 lanes
};

// Whether this build and this CPU can run the 8-lane law.
bool Avx512Supported();

// kAuto's level: kAvx512 where supported, unless the environment variable DEM_SIMD is "avx2"
// (read once, at the first call; any other value than "avx2", "avx512" or empty is ignored with
// the widest level kept). Benchmarks use DEM_SIMD to compare the two levels with one binary.
SimdLevel DefaultSimdLevel();

// kAuto resolved, and a level the CPU lacks lowered to kAvx2: the level that a World runs.
SimdLevel ResolveSimdLevel(SimdLevel requested);

// "avx512" or "avx2" (the level name recorded in /provenance); "auto" for kAuto.
std::string_view SimdLevelName(SimdLevel level);

}  // namespace dem
