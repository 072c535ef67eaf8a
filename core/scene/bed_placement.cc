#include "core/scene/bed_placement.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace dem {
namespace {

constexpr double kLoosePacking = 0.3;  // solid fraction of the placement region
constexpr int kTriesBeforeGrowing = 2000;

double CapVolume(double radius, double depth) {
  return kPi * depth * depth * (3.0 * radius - depth) / 3.0;
}

// Face-centred cubic lattice (nearest-neighbour distance just above d_max) inside the sphere,
// lowest nodes first.
Status PlaceOnLattice(const SimConfig& c, double d_max, double margin, BedPlacement* out) {
  const size_t count = out->diameter.size();
  const double s = d_max * (1.0 + 1e-6) + margin;  // nearest-neighbour distance
  const double a = std::sqrt(2.0) * s;             // cubic cell edge
  const double reach = c.tumbler_radius - 0.5 * d_max - margin;
  const int m = static_cast<int>(reach / a) + 1;
  static const double kBasis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<Vec3> nodes;
  for (int iz = -m; iz <= m; ++iz)
    for (int iy = -m; iy <= m; ++iy)
      for (int ix = -m; ix <= m; ++ix)
        for (const auto& b : kBasis) {
          const Vec3 x((ix + b[0]) * a, (iy + b[1]) * a, (iz + b[2]) * a);
          if (x.norm() <= reach) nodes.push_back(x);
        }
  if (nodes.size() < count) {
    return InvalidArgument("fill: " + std::to_string(count) +
                           " particles do not fit in the tumbler");
  }
  // Lowest first; ties broken by y then x so that the order is fixed.
  std::sort(nodes.begin(), nodes.end(), [](const Vec3& p, const Vec3& q) {
    if (p[2] != q[2]) return p[2] < q[2];
    if (p[1] != q[1]) return p[1] < q[1];
    return p[0] < q[0];
  });
  nodes.resize(count);
  out->position = std::move(nodes);
  out->region_top_z = out->position.back()[2];
  out->region_height = out->region_top_z + c.tumbler_radius;
  out->lattice = true;
  return Status::Ok();
}

}  // namespace

StatusOr<BedPlacement> PlaceBed(const SimConfig& c, int64_t count,
                                const std::function<bool()>& stop) {
  if (count <= 0) return InvalidArgument("fill: the bed would have no particle");
  std::mt19937_64 rng(c.seed);
  BedPlacement out;
  const size_t n = static_cast<size_t>(count);
  out.diameter.resize(n);
  double solid = 0.0, d_max = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const double dk = c.d * (1.0 - c.polydispersity + 2.0 * c.polydispersity * Uniform01(rng));
    out.diameter[k] = dk;
    solid += kPi / 6.0 * dk * dk * dk;
    d_max = std::max(d_max, dk);
  }
  const double R = c.tumbler_radius;
  const double margin = 1e-3 * c.d;  // no initial wall contact
  const double rc = R - 0.5 * d_max - margin;
  if (rc <= 0.0) return InvalidArgument("d: particles larger than the tumbler");

  // Cap of the sphere of radius rc (where centres may go), depth `depth` from its bottom, holding
  // the solid volume at the loose packing.
  const double target = std::min(solid / kLoosePacking, CapVolume(rc, 2.0 * rc));
  double lo = 0.0, hi = 2.0 * rc;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (CapVolume(rc, mid) < target ? lo : hi) = mid;
  }
  double depth = hi;

  // Cell grid of edge d_max over [-R, R]^3: any overlapping pair is in adjacent cells.
  const double cell = d_max;
  const int g = static_cast<int>(std::ceil(2.0 * R / cell)) + 1;
  auto coord = [&](double v) { return std::clamp(static_cast<int>((v + R) / cell), 0, g - 1); };
  std::vector<int32_t> head(static_cast<size_t>(g) * g * g, -1);
  std::vector<int32_t> next(n, -1);
  out.position.resize(n);

  for (size_t k = 0; k < n; ++k) {
    if (stop && k % 4096 == 0 && stop()) return Cancelled("cancelled during the bed placement");
    const double rk = 0.5 * out.diameter[k];
    const double reach2 = (R - rk - margin) * (R - rk - margin);
    int tries = 0;
    for (;;) {
      if (++tries > kTriesBeforeGrowing) {
        if (depth >= 2.0 * rc) {
          Status s = PlaceOnLattice(c, d_max, margin, &out);
          if (!s.ok()) return s;
          return out;
        }
        depth = std::min(2.0 * rc, depth + 0.05 * rc);
        tries = 0;
      }
      const Vec3 x(rc * (2.0 * Uniform01(rng) - 1.0), rc * (2.0 * Uniform01(rng) - 1.0),
                   -rc + depth * Uniform01(rng));
      if (x.squaredNorm() > reach2) continue;
      const int cx = coord(x[0]), cy = coord(x[1]), cz = coord(x[2]);
      bool free = true;
      for (int iz = std::max(cz - 1, 0); free && iz <= std::min(cz + 1, g - 1); ++iz)
        for (int iy = std::max(cy - 1, 0); free && iy <= std::min(cy + 1, g - 1); ++iy)
          for (int ix = std::max(cx - 1, 0); free && ix <= std::min(cx + 1, g - 1); ++ix)
            for (int32_t q = head[(static_cast<size_t>(iz) * g + iy) * g + ix]; q >= 0;
                 q = next[q]) {
              const double touch = rk + 0.5 * out.diameter[q];
              if ((out.position[q] - x).squaredNorm() < touch * touch) {
                free = false;
                break;
              }
            }
      if (!free) continue;
      out.position[k] = x;
      const size_t cidx = (static_cast<size_t>(cz) * g + cy) * g + cx;
      next[k] = head[cidx];
      head[cidx] = static_cast<int32_t>(k);
      break;
    }
  }
  out.region_top_z = -rc + depth;
  out.region_height = out.region_top_z + R;
  return out;
}

}  // namespace dem
