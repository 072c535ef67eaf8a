// How large a bed particle the rough wall's monolayer lets through. The generated layer
// (core/scene/ rough_wall_generator.h) covers 90-98% of the hexagonal count, so it has vacancies; a
// bed particle smaller than the widest one can pass between the wall spheres, and the backing shell
// behind them (core/scene/scene_builder.cc) is then what holds it.
//
// A sphere of radius a crosses the layer where its centre passes the layer's mid-surface (the
// sphere of radius rc through the wall centres) at distance >= a + d_w/2 from every wall centre.
// The widest such point is a vertex of the wall centres' spherical Voronoi diagram: the point of
// the mid-surface equidistant from three centres (on a sphere about the origin, the line through
// the origin normal to their plane) with no centre nearer. Every triangle of centres with sides
// below `kHoleSearchSpan` d_w is tried, which finds exactly every hole whose nearest centres are
// within half that span; a Fibonacci lattice of mid-surface points d_w apart finds any wider one
// (to within its spacing), and the larger of the two is reported. A few seconds for a million
// wall spheres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/engine/rough_wall.h"

namespace dem {

// Triangles with every side below this many wall diameters are searched.
inline constexpr double kHoleSearchSpan = 3.0;

struct WallHole {
  // Diameter of the largest sphere that passes the layer through its mid-surface without touching
  // a wall sphere (0 when even a point cannot), m.
  double passing_diameter = 0.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // on the mid-surface, wall frame, m
};

// The widest hole of `wall`, whose centres lie on the sphere of radius `centre_radius`.
WallHole LargestWallHole(const RoughWall& wall, double centre_radius);

}  // namespace dem
