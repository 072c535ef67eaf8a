#include "core/scene/wall_holes.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/engine/neighbor_list.h"

namespace dem {
namespace {

using Vec3 = Eigen::Vector3d;

// The wall centres binned in cells of edge `cell` (the neighbour list's CellGrid), for neighbour
// queries of up to one cell: the RoughWall's own grid is sized for contacts, and at d_w << d one
// of its cells holds hundreds of centres.
class CentreCells {
 public:
  CentreCells(const std::vector<Vec3>& centres, double cell) : centres_(centres) {
    grid_.Bin(centres, cell);
  }

  // f(k, squared distance) for every centre within `radius` (at most one cell) of p.
  template <class F>
  void ForEachWithin(const Vec3& p, double radius, F&& f) const {
    const double r2 = radius * radius;
    int lo[3], hi[3];
    const int n[3] = {grid_.nx(), grid_.ny(), grid_.nz()};
    for (int a = 0; a < 3; ++a) {
      const int c = grid_.CellCoord(p[a], a);
      lo[a] = std::max(c - 1, 0);
      hi[a] = std::min(c + 1, n[a] - 1);
    }
    for (int iz = lo[2]; iz <= hi[2]; ++iz) {
      for (int iy = lo[1]; iy <= hi[1]; ++iy) {
        for (int ix = lo[0]; ix <= hi[0]; ++ix) {
          const size_t cell = grid_.CellIndex(ix, iy, iz);
          for (uint32_t s = grid_.cell_start[cell]; s < grid_.cell_start[cell + 1]; ++s) {
            const uint32_t k = grid_.order[s];
            const double q2 = (centres_[k] - p).squaredNorm();
            if (q2 <= r2) f(k, q2);
          }
        }
      }
    }
  }

 private:
  const std::vector<Vec3>& centres_;
  CellGrid grid_;
};

// Distance from p to its nearest wall centre: from `cells` when one is within its cell, else by
// the RoughWall's search over a growing radius.
double NearestCentre(const RoughWall& wall, const CentreCells& cells, double cell, const Vec3& p) {
  double best2 = std::numeric_limits<double>::infinity();
  cells.ForEachWithin(p, cell, [&](uint32_t, double q2) { best2 = std::min(best2, q2); });
  if (std::isfinite(best2)) return std::sqrt(best2);
  for (double r = 2.0 * cell; r < 4.0 * p.norm() + 4.0 * cell; r *= 2.0) {
    wall.ForEachWithin(
        p, r, [&](size_t k) { best2 = std::min(best2, (wall.centre(k) - p).squaredNorm()); });
    if (std::isfinite(best2)) return std::sqrt(best2);
  }
  return 0.0;  // no wall at all
}

}  // namespace

WallHole LargestWallHole(const RoughWall& wall, double centre_radius) {
  const double dw = wall.diameter();
  const double span = kHoleSearchSpan * dw;
  const std::vector<Vec3>& c = wall.centres();
  const CentreCells cells(c, span);
  double best = 0.0;  // distance from the hole's centre to its three nearest wall centres
  Vec3 best_at = Vec3::Zero();

  std::vector<uint32_t> near;
  for (uint32_t i = 0; i < c.size(); ++i) {
    near.clear();
    cells.ForEachWithin(c[i], span, [&](uint32_t k, double) {
      if (k > i) near.push_back(k);
    });
    std::sort(near.begin(), near.end());  // a deterministic order of the triangles
    for (size_t a = 0; a < near.size(); ++a) {
      const Vec3 u = c[near[a]] - c[i];
      for (size_t b = a + 1; b < near.size(); ++b) {
        const Vec3 w = c[near[b]] - c[i];
        if ((c[near[a]] - c[near[b]]).squaredNorm() > span * span) continue;
        const Vec3 normal = u.cross(w);
        const double len = normal.norm();
        if (len < 1e-12 * span * span) continue;  // collinear
        Vec3 p = centre_radius / len * normal;
        if (p.dot(c[i]) < 0.0) p = -p;
        const double dist = (p - c[i]).norm();
        // A circle wider than span/2 may have a side beyond the span: the lattice below finds
        // those.
        if (dist <= best || dist > 0.5 * span) continue;
        // The three are the nearest: no centre strictly closer (a hair of slack for rounding).
        bool empty = true;
        const double limit2 = dist * dist * (1.0 - 1e-9);
        cells.ForEachWithin(p, dist, [&](uint32_t k, double q2) {
          if (q2 < limit2 && k != i && k != near[a] && k != near[b]) empty = false;
        });
        if (empty) {
          best = dist;
          best_at = p;
        }
      }
    }
  }

  // A hole wider than the triangles searched: a lattice of mid-surface points d_w apart finds it
  // (its nearest centre is then more than span/2 away), to within the lattice's spacing.
  const double area = 4.0 * M_PI * centre_radius * centre_radius;
  const int64_t points = std::max<int64_t>(16, std::llround(area / (dw * dw)));
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int64_t s = 0; s < points; ++s) {
    const double z = 1.0 - (2.0 * s + 1.0) / points;
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * s;
    const Vec3 p = centre_radius * Vec3(rho * std::cos(phi), rho * std::sin(phi), z);
    const double dist = NearestCentre(wall, cells, span, p);
    if (dist > best) {
      best = dist;
      best_at = p;
    }
  }
  WallHole hole;
  hole.passing_diameter = std::max(0.0, 2.0 * (best - 0.5 * dw));
  hole.centre = best_at;
  return hole;
}

}  // namespace dem
