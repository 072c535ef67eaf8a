// Generation of the rough wall of SPEC "Walls": the centres of a monolayer of spheres of diameter
// d_w on the sphere of radius R + d_w/2. The engine's RoughWall (core/engine/rough_wall.h) bins
// them.
#pragma once

#include <functional>

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace dem {

// Centres of a monolayer on the sphere of radius `centre_radius`, no two closer than `dw`, at least
// 90% of the hexagonal count 4 pi rc^2 / ((sqrt 3 / 2) dw^2) (91% to 98% for dw = 6 mm ... 0.25 mm
// at R = 7 cm). Deterministic for a given seed (the seed turns the wall by a random rotation).
// About a million centres (dw = 0.25 mm, R = 7 cm) take a few seconds on one thread.
// Throws std::invalid_argument unless 0 < dw < centre_radius.
// `stop` is polled between relaxation sweeps: when it turns true the generation ends early with an
// unusable wall (the caller, seeing stop() true, discards it).
std::vector<Eigen::Vector3d> GenerateRoughWallCentres(double centre_radius, double dw,
                                                      uint64_t seed,
                                                      const std::function<bool()>& stop = {});

// Hexagonal count 4 pi rc^2 / ((sqrt 3 / 2) dw^2) of the SPEC.
double HexagonalWallCount(double centre_radius, double dw);

}  // namespace dem
