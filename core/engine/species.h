// Material parameters (MercuryDPM's "species"), kept apart from per-contact state. A scene has one
// bed species; walls are modelled as infinite-mass bodies of the same material except for friction.
// Everything derived from the material (stiffness per unit reduced mass, damping, k_s / k_n) is
// computed once here and handed to the stateless contact kernel of core/engine/contact_law.h.
#pragma once

#include <cmath>

#include "core/engine/contact_law.h"

namespace dem {

struct Species {
  double density = 1308.0;       // kg/m^3
  double restitution = 0.87;     // e, normal coefficient of restitution of any binary contact
  double collision_time = 1e-4;  // tc, s: duration of any binary contact
  double friction = 0.7;         // particle-particle Coulomb coefficient
  double wall_friction = 0.7;    // particle-wall Coulomb coefficient
  double tangential_stiffness_ratio = 2.0 / 7.0;  // k_s / k_n (not in the paper; see contact_law.h)
};

// gamma_n = -ln(e) / tc, 1/s (the paper writes ln e / tc and uses its magnitude).
inline double DampingRate(const Species& s) { return -std::log(s.restitution) / s.collision_time; }

// k_n / m_eff = (pi / tc)^2 + gamma_n^2, 1/s^2.
inline double StiffnessPerReducedMass(const Species& s) {
  constexpr double kPiLocal = 3.14159265358979323846;
  const double g = DampingRate(s);
  const double w0 = kPiLocal / s.collision_time;
  return w0 * w0 + g * g;
}

inline ContactParams MakeContactParams(const Species& s, double mu) {
  ContactParams p;
  p.kn_per_meff = StiffnessPerReducedMass(s);
  p.damping_per_meff = 2.0 * DampingRate(s);
  p.ks_over_kn = s.tangential_stiffness_ratio;
  p.mu = mu;
  return p;
}
inline ContactParams ParticleContactParams(const Species& s) {
  return MakeContactParams(s, s.friction);
}
inline ContactParams WallContactParams(const Species& s) {
  return MakeContactParams(s, s.wall_friction);
}

inline double SphereMass(double density, double diameter) {
  constexpr double kPiLocal = 3.14159265358979323846;
  return density * kPiLocal / 6.0 * diameter * diameter * diameter;
}

// k_n of two nominal particles of diameter d (m_eff = m / 2): the figure the paper quotes.
inline double NominalStiffness(const Species& s, double d) {
  return 0.5 * SphereMass(s.density, d) * StiffnessPerReducedMass(s);
}

}  // namespace dem
