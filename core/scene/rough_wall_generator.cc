// Rough wall of SPEC "Walls": generation of the monolayer (its binning is
// core/engine/rough_wall.cc).
//
// Generation (GenerateRoughWallCentres) is single-threaded and deterministic for a seed. It works
// on the unit sphere with d = dw / rc (1 + 1e-9), the chord that stands for dw, and alpha = 2
// asin(d / 2), the polar-angle step at which two points are d apart whatever their azimuths.
//
//  1. Banded hexagonal construction (all sizes). Polar angle theta runs from the north pole south:
//     - a polar cap: a planar hexagonal patch mapped by the azimuthal equidistant projection,
//     spaced so
//       that the projection's tangential shrinkage sin(t) / t cannot bring two points closer than
//       d;
//     - bands of rings: all rings of a band hold the same count k and are offset from their
//       neighbours by half a spacing, which is locally a hexagonal lattice; each next ring sits at
//       the exact polar angle where its nearest neighbours in the previous ring are d away. k is
//       the largest count every ring of the band allows, and the band length is the one that
//       maximises the band's density; a new band (a new count, arbitrary relative azimuths) starts
//       alpha after the last ring, as a seam with a meridian gap;
//     - a south cap filling what is left.
//     The cap size is chosen by counting all plans over a range of cap radii. Every distance is
//     built to be >= d exactly, so the exact check below normally removes nothing. The result is
//     91% (6 mm) to 98% (0.25 mm) of the hexagonal count at R = 7 cm, in O(N) (about 1 s for 1.1
//     million). The loss is in the seams and in the rings that a band's k leaves loose, which weigh
//     more for big dw / rc. Hence:
//  2. For small walls that stay below kRelaxGoal, also a relaxed Fibonacci wall: N =
//  ceil(kRelaxGoal
//     hex) golden-angle points, then Gauss-Seidel constraint projection (each pair closer than
//     dw (1 + kRelaxMargin) is pushed apart towards that distance, over-relaxed, in place) with a
//     projection back onto the sphere after every sweep. Pairs come from a Verlet list (radius +
//     skin), rebuilt once any point has moved more than skin / 2, so no close pair is ever missed.
//     It does not scale (the Fibonacci lattice needs shear on its own length scale to become
//     hexagonal, so sweeps grow with N), hence only for small walls, and the larger of the two
//     valid walls is kept.
//  3. Exact check of the final set: a fresh grid search over all pairs closer than
//     dw (1 + kAcceptMargin); one point of each such pair is removed (greedy, fixed order).
//     Removing only increases distances, so the no-overlap guarantee holds whatever happened
//     before.
// The seed turns the whole wall by a uniform random rotation (and the Fibonacci lattice alike).
#include "core/scene/rough_wall_generator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

namespace dem {
namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

// The construction targets chord d = dw / rc (1 + kBuildMargin): distances are then >= dw by a
// margin far above rounding, while the wall particles still "just touch".
constexpr double kBuildMargin = 1e-9;
// Accepted minimum distance dw (1 + kAcceptMargin): a few ulps of headroom so that any consumer
// that computes |a - b| >= dw or |a - b|^2 >= dw^2 in double agrees with the check.
constexpr double kAcceptMargin = 1e-12;
// Cap radii (polar angle, rad) tried by the banded construction.
constexpr double kCapStep = 0.025, kCapMax = 0.8;
// Relaxed Fibonacci wall: tried when the banded one is below kRelaxGoal of hex and hex is at most
// kRelaxMaxHex (dw >= 2.7 mm at R = 7 cm; in practice 3.5 mm and up, where banded < 93%).
constexpr double kRelaxGoal = 0.93;
constexpr double kRelaxMaxHex = 10000;
// Pairs are pushed to dw (1 + kRelaxMargin), so that none is marginal at the end.
constexpr double kRelaxMargin = 1e-3;
constexpr double kRelaxSkin = 0.1;     // Verlet skin, units of dw
constexpr double kRelaxOmega = 1.5;    // over-relaxation: ~3x fewer sweeps than 1; 1.9 diverges
constexpr int kRelaxMaxSweeps = 8000;  // converges in ~2,000 at dw = 4 and 6 mm

double Sq(double x) { return x * x; }

// Points sorted by the cell of a uniform 3D grid; only the sorted keys are stored, so memory is
// O(N) however many (mostly empty) cells the cube around the thin shell has.
class SortedCells {
 public:
  // Sorts `p` in place by cell. Cells have edge >= `cell_min` and cover [-extent, extent]^3 with
  // one empty layer of padding on every side, so neighbour keys never wrap onto occupied cells.
  void Build(std::vector<Vec3>& p, double extent, double cell_min) {
    const double span = 2.0 * extent;
    const uint64_t inner = std::max<uint64_t>(1, static_cast<uint64_t>(span / cell_min));
    const double cell = span / static_cast<double>(inner);
    n_ = inner + 2;
    if (n_ > (uint64_t{1} << 21)) throw std::invalid_argument("rough wall: dw too small for grid");
    const double lo = -extent - cell;
    const size_t m = p.size();
    key_.resize(m);
    std::vector<uint32_t> idx(m);
    for (size_t k = 0; k < m; ++k) {
      uint64_t c[3];
      for (int a = 0; a < 3; ++a) {
        const double t = std::floor((p[k][a] - lo) / cell);
        // Points are within `extent`, so the clamp only guards rounding at the border.
        c[a] = static_cast<uint64_t>(std::clamp(t, 1.0, static_cast<double>(n_ - 2)));
      }
      key_[k] = (c[0] * n_ + c[1]) * n_ + c[2];
      idx[k] = static_cast<uint32_t>(k);
    }
    int bits = 1;
    while ((uint64_t{1} << bits) < n_ * n_ * n_) ++bits;
    RadixSort(bits, idx);
    std::vector<Vec3> sorted(m);
    for (size_t k = 0; k < m; ++k) sorted[k] = p[idx[k]];
    p.swap(sorted);
  }

  // Calls f(i, j), i < j in sorted order, for every pair closer than `radius` (<= the cell edge),
  // in a fixed order. Only the 13 "forward" neighbour cells are visited: with keys ordered x, y, z
  // (z fastest) they are the rest of the own column (key + 1) and four column ranges of three keys,
  // key + off .. key + off + 2, whose starts grow with the key, so each range is found by a pointer
  // that only moves forward: the whole search is linear after the sort.
  template <class F>
  void ForEachPairWithin(const std::vector<Vec3>& p, double radius, F&& f) const {
    const double r2 = radius * radius;
    const size_t m = p.size();
    const uint64_t off[4] = {n_ - 1, n_ * n_ - n_ - 1, n_ * n_ - 1, n_ * n_ + n_ - 1};
    size_t ptr[4] = {0, 0, 0, 0};
    for (size_t a = 0; a < m;) {
      const uint64_t key = key_[a];
      size_t b = a;
      while (b < m && key_[b] == key) ++b;
      for (size_t i = a; i < b; ++i) {
        const Vec3 pi = p[i];
        for (size_t j = i + 1; j < m && key_[j] <= key + 1; ++j) {
          if ((p[j] - pi).squaredNorm() < r2) f(i, j);
        }
      }
      for (int o = 0; o < 4; ++o) {
        const uint64_t first = key + off[o];
        size_t& s = ptr[o];
        while (s < m && key_[s] < first) ++s;
        for (size_t j = s; j < m && key_[j] <= first + 2; ++j) {
          const Vec3 pj = p[j];
          for (size_t i = a; i < b; ++i) {
            if ((pj - p[i]).squaredNorm() < r2) f(i, j);
          }
        }
      }
      a = b;
    }
  }

 private:
  // Stable LSD radix sort of key_ (low `bits` bits significant), permuting idx alongside.
  void RadixSort(int bits, std::vector<uint32_t>& idx) {
    constexpr int kDigit = 11;
    constexpr size_t kBuckets = size_t{1} << kDigit;
    const size_t m = key_.size();
    std::vector<uint64_t> key2(m);
    std::vector<uint32_t> idx2(m);
    std::vector<size_t> count(kBuckets);
    for (int shift = 0; shift < bits; shift += kDigit) {
      std::fill(count.begin(), count.end(), 0);
      for (size_t k = 0; k < m; ++k) ++count[(key_[k] >> shift) & (kBuckets - 1)];
      size_t sum = 0;
      for (size_t d = 0; d < kBuckets; ++d) {
        const size_t c = count[d];
        count[d] = sum;
        sum += c;
      }
      for (size_t k = 0; k < m; ++k) {
        const size_t pos = count[(key_[k] >> shift) & (kBuckets - 1)]++;
        key2[pos] = key_[k];
        idx2[pos] = idx[k];
      }
      key_.swap(key2);
      idx.swap(idx2);
    }
  }

  uint64_t n_ = 1;
  std::vector<uint64_t> key_;
};

// Uniform double in [0, 1) from the top 53 bits: the same on every platform, unlike
// std::uniform_real_distribution.
double Uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Uniform random rotation (unit quaternion by Shoemake's method).
Eigen::Matrix3d RandomRotation(uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double u1 = Uniform01(rng), u2 = Uniform01(rng), u3 = Uniform01(rng);
  const Eigen::Quaterniond q(
      std::sqrt(u1) * std::cos(2.0 * kPi * u3), std::sqrt(1.0 - u1) * std::sin(2.0 * kPi * u2),
      std::sqrt(1.0 - u1) * std::cos(2.0 * kPi * u2), std::sqrt(u1) * std::sin(2.0 * kPi * u3));
  return q.normalized().toRotationMatrix();
}

// Unit vectors turned by `rot` and scaled onto the sphere of radius rc (normalised again, so that
// every radius is rc to rounding).
void PlaceOnSphere(std::vector<Vec3>& p, const Eigen::Matrix3d& rot, double rc) {
  for (Vec3& q : p) q = rc * (rot * q).normalized();
}

// ---- Exact check
// ---------------------------------------------------------------------------------

// Removes one point of every pair closer than dw (1 + kAcceptMargin), greedily in pair order.
// Sorts `p` by cell. Returns the number removed.
size_t RemoveOverlaps(std::vector<Vec3>& p, double rc, double dw) {
  const double accept = dw * (1.0 + kAcceptMargin);
  SortedCells cells;
  cells.Build(p, rc * (1.0 + 1e-9), accept);
  std::vector<char> removed(p.size(), 0);
  size_t count = 0;
  cells.ForEachPairWithin(p, accept, [&](size_t i, size_t j) {
    if (!removed[i] && !removed[j]) {
      removed[j] = 1;
      ++count;
    }
  });
  if (count > 0) {
    size_t w = 0;
    for (size_t k = 0; k < p.size(); ++k) {
      if (!removed[k]) p[w++] = p[k];
    }
    p.resize(w);
  }
  return count;
}

// ---- Banded construction (unit sphere)
// -----------------------------------------------------------

// Largest number of equally spaced points on the ring at polar angle theta with chord >= d.
int64_t MaxRingCount(double theta, double d) {
  const double s = std::sin(theta);
  if (d >= 2.0 * s) return 1;
  return std::max<int64_t>(1, static_cast<int64_t>(std::floor(kPi / std::asin(d / (2.0 * s)))));
}

// Polar angle of the next ring after the one at theta1, both with k points and offset by half a
// spacing: the smallest theta2 > theta1 whose nearest pair (azimuth difference pi / k) is d apart.
// cos(gamma) = cos t1 cos t2 + c sin t1 sin t2 = A cos(t2 - beta), c = cos(pi / k), solved for
// cos(gamma) = 1 - d^2 / 2. Never closer than alpha / 2, which keeps rings two apart (same
// azimuths) alpha apart.
double NextRingTheta(double theta1, int64_t k, double d, double alpha) {
  const double c = k > 1 ? std::cos(kPi / static_cast<double>(k)) : -1.0;
  const double a = std::hypot(std::cos(theta1), c * std::sin(theta1));
  const double beta = std::atan2(c * std::sin(theta1), std::cos(theta1));
  const double target = 1.0 - 0.5 * d * d;
  double theta2 = theta1 + 0.5 * alpha;
  if (target < a) theta2 = std::max(theta2, beta + std::acos(target / a));
  return theta2;
}

struct Ring {
  double theta;
  int64_t k;
  double phase;  // azimuth of the first point, in units of the spacing 2 pi / k
};

// One band starting at theta_first. For each number of rings m, k is the largest count that every
// ring allows (a fixed point, as the ring positions depend slightly on k); the band's density is
// counted over its zone, from its first ring to where the next band may start (alpha past its last
// ring). Returns the densest band, or nothing if no ring fits before theta_limit.
std::vector<Ring> PlanBand(double theta_first, double theta_limit, double d, double alpha) {
  std::vector<Ring> best;
  double best_density = 0.0;
  int64_t k = MaxRingCount(theta_first, d);
  std::vector<double> thetas;
  for (size_t m = 1;; ++m) {
    for (;;) {
      thetas.assign(1, theta_first);
      while (thetas.size() < m) thetas.push_back(NextRingTheta(thetas.back(), k, d, alpha));
      int64_t kmin = k;
      for (double t : thetas) kmin = std::min(kmin, MaxRingCount(t, d));
      if (kmin >= k) break;
      k = kmin;
    }
    if (thetas.back() > theta_limit) break;
    const double zone = std::cos(theta_first) - std::cos(std::min(kPi, thetas.back() + alpha));
    const double density = static_cast<double>(m) * static_cast<double>(k) / zone;
    if (density > best_density) {
      best_density = density;
      best.clear();
      for (size_t r = 0; r < m; ++r)
        best.push_back({thetas[r], k, 0.5 * static_cast<double>(r % 2)});
    } else if (density < 0.98 * best_density) {
      break;  // well past the optimum: longer bands only get looser
    }
  }
  return best;
}

// Hexagonal patch of polar-angle radius `cap` around the north pole, by the azimuthal equidistant
// projection (polar angle = planar radius). It keeps radial distances and shrinks tangential ones
// by sin(t) / t >= sin(cap) / cap, so a lattice spacing of alpha cap / sin(cap) keeps every pair at
// least alpha apart along the sphere, hence d apart.
std::vector<Vec3> PolarCap(double cap, double alpha) {
  std::vector<Vec3> p;
  if (cap < 0.0) return p;
  const double a = (cap > 1e-6 ? cap / std::sin(cap) : 1.0) * alpha * (1.0 + kBuildMargin);
  const double h = 0.5 * std::sqrt(3.0) * a;
  const int64_t nj = static_cast<int64_t>(std::ceil(cap / h)) + 1;
  const int64_t ni = static_cast<int64_t>(std::ceil(cap / a)) + 2;
  for (int64_t j = -nj; j <= nj; ++j) {
    for (int64_t i = -ni; i <= ni; ++i) {
      const double u = (static_cast<double>(i) + 0.5 * static_cast<double>(j & 1)) * a;
      const double v = static_cast<double>(j) * h;
      const double r = std::hypot(u, v);
      if (r > cap) continue;
      const double s = r > 0.0 ? std::sin(r) / r : 1.0;
      p.emplace_back(s * u, s * v, std::cos(r));
    }
  }
  return p;
}

double MaxPolarAngle(const std::vector<Vec3>& points) {
  double t = 0.0;
  for (const Vec3& q : points) t = std::max(t, std::atan2(std::hypot(q.x(), q.y()), q.z()));
  return t;
}

struct BandedPlan {
  std::vector<Vec3> north, south;  // caps on the unit sphere, the south one already mirrored
  std::vector<Ring> rings;
  size_t count() const {
    size_t n = north.size() + south.size();
    for (const Ring& r : rings) n += static_cast<size_t>(r.k);
    return n;
  }
};

// North cap of radius `cap`, then bands southwards while their rings stay at least `cap` from the
// south pole, then a south cap filling what is left (alpha short of the last ring).
BandedPlan PlanBanded(double cap, double d, double alpha) {
  BandedPlan plan;
  plan.north = PolarCap(cap, alpha);
  double theta = MaxPolarAngle(plan.north) + alpha;
  const double limit = kPi - cap;
  while (theta <= limit) {
    const std::vector<Ring> band = PlanBand(theta, limit, d, alpha);
    if (band.empty()) break;
    theta = band.back().theta + alpha;
    plan.rings.insert(plan.rings.end(), band.begin(), band.end());
  }
  plan.south = PolarCap(kPi - theta, alpha);
  for (Vec3& q : plan.south) q.z() = -q.z();
  return plan;
}

std::vector<Vec3> BandedWall(double rc, double dw, uint64_t seed,
                             const std::function<bool()>& stop) {
  const double d = dw / rc * (1.0 + kBuildMargin);
  const double alpha = 2.0 * std::asin(0.5 * d);
  BandedPlan best;
  for (int s = 0; s * kCapStep <= kCapMax + 1e-12; ++s) {
    if (stop && stop()) break;
    BandedPlan plan = PlanBanded(s * kCapStep, d, alpha);
    if (plan.count() > best.count()) best = std::move(plan);
  }
  std::vector<Vec3> p;
  p.reserve(best.count());
  p.insert(p.end(), best.north.begin(), best.north.end());
  for (const Ring& r : best.rings) {
    const double st = std::sin(r.theta), ct = std::cos(r.theta);
    const double step = 2.0 * kPi / static_cast<double>(r.k);
    for (int64_t i = 0; i < r.k; ++i) {
      const double phi = (static_cast<double>(i) + r.phase) * step;
      p.emplace_back(st * std::cos(phi), st * std::sin(phi), ct);
    }
  }
  p.insert(p.end(), best.south.begin(), best.south.end());
  PlaceOnSphere(p, RandomRotation(seed), rc);
  return p;
}

// ---- Relaxed Fibonacci wall (small walls)
// --------------------------------------------------------

std::vector<Vec3> RelaxedFibonacciWall(size_t n, double rc, double dw, uint64_t seed,
                                       const std::function<bool()>& stop) {
  // Golden-angle lattice on the unit sphere.
  std::vector<Vec3> p(n);
  const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
  for (size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * static_cast<double>(i) + 1.0) / static_cast<double>(n);
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double t = static_cast<double>(i) * golden;
    const double phi = 2.0 * kPi * (t - std::floor(t));
    p[i] = Vec3(rho * std::cos(phi), rho * std::sin(phi), z);
  }
  PlaceOnSphere(p, RandomRotation(seed), rc);

  const double s = dw * (1.0 + kRelaxMargin);
  const double s2 = s * s;
  const double accept2 = Sq(dw * (1.0 + kAcceptMargin));
  const double skin = kRelaxSkin * dw;
  const double list_radius = s + skin;
  const double extent = rc * (1.0 + 1e-9) + skin;
  SortedCells cells;
  std::vector<uint32_t> pairs;
  std::vector<Vec3> ref;
  bool rebuild = true;
  for (int sweep = 0; sweep < kRelaxMaxSweeps; ++sweep) {
    if (stop && stop()) break;
    if (rebuild) {
      cells.Build(p, extent, list_radius);
      pairs.clear();
      cells.ForEachPairWithin(p, list_radius, [&](size_t i, size_t j) {
        pairs.push_back(static_cast<uint32_t>(i));
        pairs.push_back(static_cast<uint32_t>(j));
      });
      ref = p;
    }
    for (size_t k = 0; k < pairs.size(); k += 2) {
      Vec3& a = p[pairs[k]];
      Vec3& b = p[pairs[k + 1]];
      const Vec3 d = a - b;
      const double r2 = d.squaredNorm();
      if (r2 < s2 && r2 > 0.0) {
        const double r = std::sqrt(r2);
        const Vec3 push = (kRelaxOmega * 0.5 * (s - r) / r) * d;
        a += push;
        b -= push;
      }
    }
    double disp2 = 0.0;
    for (size_t k = 0; k < p.size(); ++k) {
      p[k] *= rc / p[k].norm();
      disp2 = std::max(disp2, (p[k] - ref[k]).squaredNorm());
    }
    rebuild = disp2 > Sq(0.5 * skin);
    if (!rebuild) {
      // The list still holds every pair closer than s: done when none is closer than dw.
      bool done = true;
      for (size_t k = 0; k < pairs.size() && done; k += 2) {
        done = (p[pairs[k]] - p[pairs[k + 1]]).squaredNorm() >= accept2;
      }
      if (done) break;
    }
  }
  return p;  // may still overlap if the sweep cap was hit: the caller's exact check removes those
}

}  // namespace

double HexagonalWallCount(double centre_radius, double dw) {
  return 4.0 * kPi * centre_radius * centre_radius / (0.5 * std::sqrt(3.0) * dw * dw);
}

std::vector<Eigen::Vector3d> GenerateRoughWallCentres(double centre_radius, double dw,
                                                      uint64_t seed,
                                                      const std::function<bool()>& stop) {
  if (!(dw > 0.0) || !std::isfinite(centre_radius) || !(centre_radius > dw)) {
    throw std::invalid_argument("GenerateRoughWallCentres: need 0 < dw < centre_radius");
  }
  const double rc = centre_radius;
  const double hex = HexagonalWallCount(rc, dw);
  if (!(hex < 2e9)) throw std::invalid_argument("GenerateRoughWallCentres: dw too small");
  std::vector<Vec3> wall = BandedWall(rc, dw, seed, stop);
  if (stop && stop()) return wall;
  RemoveOverlaps(wall, rc, dw);
  if (hex <= kRelaxMaxHex) {
    // Relaxed walls at kRelaxGoal, then (only if that failed and the wall is still short, which
    // happens for dw / rc beyond the SPEC's range) at lower fractions down to 90%.
    for (double f = kRelaxGoal; f > 0.895; f -= 0.01) {
      if (static_cast<double>(wall.size()) >= f * hex || (stop && stop())) break;
      std::vector<Vec3> relaxed =
          RelaxedFibonacciWall(static_cast<size_t>(std::ceil(f * hex)), rc, dw, seed, stop);
      RemoveOverlaps(relaxed, rc, dw);
      if (relaxed.size() > wall.size()) wall.swap(relaxed);
    }
  }
  return wall;
}

}  // namespace dem
