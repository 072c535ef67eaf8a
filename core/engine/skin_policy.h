// The Verlet skin that follows the step (World with WorldConfig::adaptive_skin).
//
// The neighbour list holds the pairs closer than r_i + r_j + skin and stays valid until some
// particle has moved skin/2, so with u the largest displacement per step it is rebuilt every
// skin / (2 u) steps. A wider skin lists more pairs, each of which costs a distance test in every
// step's force loop; a narrower one rebuilds more often. Per particle and step, with sigma = skin /
// d_max and mu = u / d_max (u in metres per step, so the time step enters through it):
//
//   cost(sigma) = kPairCost P(sigma) + kBuildCost 2 mu / sigma + (what the skin does not change),
//   P(sigma)    = kPairsAtZeroSkin + kPairsPerSkin sigma   (listed pairs per particle),
//
// least at sigma = sqrt(2 kBuildCost mu / (kPairCost kPairsPerSkin)) ~ sqrt(35 mu). Choose takes
// the cheapest sigma of a grid of kGridStep within [kMinFraction, kMaxFraction]: a coarse grid, so
// that the noise of the measured u rarely changes the skin. The two costs are fitted to the wall
// time of dem_step_bench on bench-4mm at the fast preset (2 threads, skins 0.2 to 0.6; bench/
// RESULTS.md, "The skin follows the step"): a build costs as much as 153 listed pairs' steps.
// Callgrind's instruction counts over the same skins give 68 (bench/skin_sweep.sh): the build's
// scattered memory accesses and its serial parts cost more time than their instructions say,
// and time is what a user waits for. u comes from the run itself: World measures the largest
// displacement since the last build at each build. The reference step (mu ~ 2e-4) keeps the
// narrowest skin; the fast preset takes 0.45 (bench-4mm) to 0.6 (paper-2mm). A skin that is too
// narrow or too wide costs time only: the rebuild test keeps every list valid whatever it is.
#pragma once

namespace dem {

struct SkinPolicy {
  static constexpr double kMinFraction = 0.1;  // of the largest diameter
  static constexpr double kMaxFraction = 0.6;
  static constexpr double kGridStep = 0.05;
  // Listed pairs (the half list, j > i) per bed particle against sigma, fitted to the dense beds
  // of bench/RESULTS.md ("Scaling"): 4.1 to 4.6 at 0.2, 5.8 at 0.35, 7.2 at 0.5. A falling or
  // flowing bed lists fewer. The memory estimate (core/run/memory_estimate.cc) counts them too.
  static constexpr double kPairsAtZeroSkin = 2.9;
  static constexpr double kPairsPerSkin = 8.7;
  // Wall time per listed pair and step, and per particle and build, ns (2 threads, x86-64-v3
  // build, the 2-core AMD EPYC VM of bench/RESULTS.md); only their ratio matters.
  static constexpr double kPairCost = 3.59;
  static constexpr double kBuildCost = 548.0;

  // Modelled cost per particle and step of skin fraction sigma at displacement mu (both in units
  // of the largest diameter), ns, less what the skin does not change.
  static double Cost(double sigma, double mu);
  // The skin, m, for the fastest particle's displacement per step u (m) and the largest diameter
  // d_max (m).
  static double Choose(double u, double d_max);
  // The farthest a bed particle's centre can be from a wall sphere's centre and still be listed
  // against it at any skin Choose may take: the two radii and the widest skin. The rough wall's
  // candidate grid (RoughWall's reach) is sized by it.
  static constexpr double WidestWallReach(double d_max, double d_wall) {
    return 0.5 * d_max + 0.5 * d_wall + kMaxFraction * d_max;
  }
};

}  // namespace dem
