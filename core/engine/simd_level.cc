#include "core/engine/simd_level.h"

#include <cstdlib>
#include <cstring>

#include "core/engine/simd.h"

namespace dem {

bool Avx512Supported() {
#if defined(DEM_HAVE_AVX512)
  // libgcc's and compiler-rt's checks include the OS's support for the zmm state (XCR0). A
  // valgrind CPU reports none of these, so tools that cannot decode AVX-512 get the 4-lane law.
  static const bool supported =
      (__builtin_cpu_init(), true) &&  // safe before main() too
      __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512cd");
  return supported;
#else
  return false;
#endif
}

SimdLevel DefaultSimdLevel() {
  static const SimdLevel level = [] {
    const char* env = std::getenv("DEM_SIMD");
    if (env != nullptr && std::strcmp(env, "avx2") == 0) return SimdLevel::kAvx2;
    return Avx512Supported() ? SimdLevel::kAvx512 : SimdLevel::kAvx2;
  }();
  return level;
}

SimdLevel ResolveSimdLevel(SimdLevel requested) {
  if (requested == SimdLevel::kAuto) return DefaultSimdLevel();
  if (requested == SimdLevel::kAvx512 && !Avx512Supported()) return SimdLevel::kAvx2;
  return requested;
}

std::string_view SimdLevelName(SimdLevel level) {
  switch (level) {
    case SimdLevel::kAuto: return "auto";
    case SimdLevel::kAvx2: return "avx2";
    case SimdLevel::kAvx512: return "avx512";
  }
  return "auto";
}

}  // namespace dem
