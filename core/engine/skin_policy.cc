#include "core/engine/skin_policy.h"

#include <cmath>

namespace dem {

double SkinPolicy::Cost(double sigma, double mu) {
  const double pairs = kPairsAtZeroSkin + kPairsPerSkin * sigma;
  return kPairCost * pairs + kBuildCost * 2.0 * mu / sigma;
}

double SkinPolicy::Choose(double u, double d_max) {
  const double mu = u / d_max;
  const int n = static_cast<int>(std::lround((kMaxFraction - kMinFraction) / kGridStep));
  double best = kMinFraction, best_cost = Cost(kMinFraction, mu);
  for (int k = 1; k <= n; ++k) {
    const double sigma = kMinFraction + k * kGridStep;
    const double c = Cost(sigma, mu);
    if (c < best_cost) {
      best = sigma;
      best_cost = c;
    }
  }
  return best * d_max;
}

}  // namespace dem
