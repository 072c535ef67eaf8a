// Touching pairs by a search of all pairs, for the tests that check the neighbour lists.
#pragma once

#include <cstdint>
#include <set>
#include <utility>

#include "core/engine/particles.h"

namespace dem {

// Pairs (i < j, current indices) whose surfaces are closer than `gap`: with gap 0, those whose
// spheres overlap; with the skin, those a neighbour list must hold.
inline std::set<std::pair<uint32_t, uint32_t>> BruteForce(const Particles& p, double gap = 0.0) {
  std::set<std::pair<uint32_t, uint32_t>> out;
  for (uint32_t i = 0; i < p.size(); ++i)
    for (uint32_t j = i + 1; j < p.size(); ++j) {
      const double rs = p.radius[i] + p.radius[j] + gap;
      if ((p.x[i] - p.x[j]).squaredNorm() < rs * rs) out.emplace(i, j);
    }
  return out;
}

}  // namespace dem
