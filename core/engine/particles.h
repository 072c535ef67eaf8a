// Bed particles as a structure of arrays. Only the engine's integrator and force compute write
// these; analyzers (kinetic energy, mean fields, guards) read them.
//
// Arrays may be permuted for memory locality at neighbour-list rebuilds (see NeighborList): `id`
// keeps each particle's original index so that outputs come back in insertion order.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include <Eigen/Geometry>  // cross products
#include "core/engine/archive.h"

namespace dem {

using Vec3 = Eigen::Vector3d;
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 arrays are flat arrays of doubles");

// The doubles of a Vec3 array, three per element, as the hot loops index them. A cast rather than
// data()->data(), which calls a member through the null pointer of an empty array.
inline double* Flat(std::vector<Vec3>& v) { return reinterpret_cast<double*>(v.data()); }
inline const double* Flat(const std::vector<Vec3>& v) {
  return reinterpret_cast<const double*>(v.data());
}

struct Particles {
  // State
  std::vector<Vec3> x;  // position, m
  std::vector<Vec3> v;  // velocity, m/s
  std::vector<Vec3> w;  // angular velocity, rad/s
  // Accumulators of the current step
  std::vector<Vec3> f;       // force, N
  std::vector<Vec3> torque;  // torque, N m
  // Constant per particle
  std::vector<double> radius;       // m
  std::vector<double> mass;         // kg
  std::vector<double> inv_mass;     // 1/kg
  std::vector<double> inv_inertia;  // 1/(kg m^2), solid sphere I = m d^2 / 10
  std::vector<int64_t> id;          // insertion index

  size_t size() const { return x.size(); }

  // Adds a solid sphere of the given density; returns its current index (== its id).
  size_t Add(const Vec3& position, const Vec3& velocity, const Vec3& angular_velocity,
             double diameter, double density);

  // Reorders every array so that new index k holds old particle order[k].
  void Permute(const std::vector<uint32_t>& order);

  // Every array, forces included (the next half kick uses them), for checkpoints.
  void Visit(Archive& ar) {
    ar.Field("x", x);
    ar.Field("v", v);
    ar.Field("w", w);
    ar.Field("f", f);
    ar.Field("torque", torque);
    ar.Field("radius", radius);
    ar.Field("mass", mass);
    ar.Field("inv_mass", inv_mass);
    ar.Field("inv_inertia", inv_inertia);
    ar.Field("id", id);
    const size_t n = x.size();
    for (size_t s : {v.size(), w.size(), f.size(), torque.size(), radius.size(), mass.size(),
                     inv_mass.size(), inv_inertia.size(), id.size()})
      if (s != n) ar.Fail("particles: arrays of different lengths");
  }
};

// Copies `values` so that new[k] = values[order[k]].
template <class T>
void PermuteVector(std::vector<T>& values, const std::vector<uint32_t>& order) {
  std::vector<T> out(order.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = values[order[k]];
  values.swap(out);
}

inline size_t Particles::Add(const Vec3& position, const Vec3& velocity,
                             const Vec3& angular_velocity, double diameter, double density) {
  constexpr double kPiLocal = 3.14159265358979323846;
  const double m = density * kPiLocal / 6.0 * diameter * diameter * diameter;
  x.push_back(position);
  v.push_back(velocity);
  w.push_back(angular_velocity);
  f.push_back(Vec3::Zero());
  torque.push_back(Vec3::Zero());
  radius.push_back(0.5 * diameter);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(10.0 / (m * diameter * diameter));
  id.push_back(static_cast<int64_t>(id.size()));
  return x.size() - 1;
}

inline void Particles::Permute(const std::vector<uint32_t>& order) {
  PermuteVector(x, order);
  PermuteVector(v, order);
  PermuteVector(w, order);
  PermuteVector(f, order);
  PermuteVector(torque, order);
  PermuteVector(radius, order);
  PermuteVector(mass, order);
  PermuteVector(inv_mass, order);
  PermuteVector(inv_inertia, order);
  PermuteVector(id, order);
}

}  // namespace dem
