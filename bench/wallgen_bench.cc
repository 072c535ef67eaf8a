// Rough-wall generator benchmark (SPEC "Walls", R = 7 cm): for each d_w, the wall count, its
// fraction of the hexagonal count, the exact minimum centre distance over d_w, the generation time
// and the time to bin the wall in a RoughWall grid (query radius (2 mm + d_w) / 2, a 2 mm bed).
//   dem_wallgen_bench [seed] [dw_mm ...]     default: seed 1, d_w = 0.25 0.5 1 2 4 6 mm
// The minimum distance comes from the RoughWall grid, which the tests check against brute force and
// which shares no code with the generator's own search.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <vector>

#include "core/engine/rough_wall.h"
#include "core/scene/rough_wall_generator.h"

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  const double radius = 0.07;
  const uint64_t seed = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1;
  std::vector<double> dws_mm = {0.25, 0.5, 1.0, 2.0, 4.0, 6.0};
  if (argc > 2) {
    dws_mm.clear();
    for (int a = 2; a < argc; ++a) dws_mm.push_back(std::atof(argv[a]));
  }
  std::printf("# R = %.3f m, seed %llu\n", radius, static_cast<unsigned long long>(seed));
  std::printf("%7s %9s %9s %7s %13s %8s %7s\n", "dw_mm", "count", "hex", "frac", "min_d/dw",
              "gen_s", "bin_s");
  for (double dw_mm : dws_mm) {
    const double dw = dw_mm * 1e-3;
    const double rc = radius + 0.5 * dw;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<Eigen::Vector3d> centres = dem::GenerateRoughWallCentres(rc, dw, seed);
    const double gen_s = Seconds(t0);
    const size_t count = centres.size();
    const double hex = dem::HexagonalWallCount(rc, dw);

    t0 = std::chrono::steady_clock::now();
    const dem::RoughWall bed_wall(centres, dw, 0.5 * (2e-3 + dw));
    const double bin_s = Seconds(t0);

    const dem::RoughWall wall(std::move(centres), dw, 1.5 * dw);
    double min2 = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < wall.size(); ++k) {
      wall.ForEachWithin(wall.centre(k), 1.5 * dw, [&](uint32_t j) {
        if (j != k) min2 = std::min(min2, (wall.centre(j) - wall.centre(k)).squaredNorm());
      });
    }
    std::printf("%7.2f %9zu %9.0f %7.4f %13.10f %8.3f %7.3f\n", dw_mm, count, hex,
                static_cast<double>(count) / hex, std::sqrt(min2) / dw, gen_s, bin_s);
    std::fflush(stdout);
  }
  return 0;
}
