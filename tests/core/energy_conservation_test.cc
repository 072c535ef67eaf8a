// Velocity Verlet on a conservative system: frictionless elastic spheres (e = 1, mu = 0) bouncing
// in a closed smooth sphere, no gravity. Total energy (kinetic + spring) is conserved up to the
// O(dt^2) error of the integrator.
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "core/engine/world.h"
#include "core/scene/bed_placement.h"

namespace dem {
namespace {

struct EnergyError {
  double free_flight;  // largest |E - E0| / E0 at instants with no contact: the accumulated drift
  double in_contact;   // largest while some spring is loaded (VV's bounded O(dt^2) oscillation)
  int64_t contact_steps;
};

EnergyError MaxEnergyError(double dt_fraction, double duration) {
  WorldConfig c;
  c.species.restitution = 1.0;
  c.species.friction = 0.0;
  c.species.wall_friction = 0.0;
  c.dt = c.species.collision_time / dt_fraction;
  c.gravity = Vec3::Zero();
  World w(c);
  const double R = 0.025, d = 0.006;
  w.SetSmoothWall(R);
  std::mt19937_64 rng(7);
  // 27 spheres on a cubic lattice, random velocities of up to ~0.3 m/s.
  for (int k = 0; k < 27; ++k) {
    const Vec3 x((k % 3 - 1) * 0.011, (k / 3 % 3 - 1) * 0.011, (k / 9 - 1) * 0.011);
    const Vec3 v(Uniform01(rng) - 0.5, Uniform01(rng) - 0.5, Uniform01(rng) - 0.5);
    w.AddParticle(x, 0.6 * v, d * (0.95 + 0.1 * Uniform01(rng)));
  }
  const double e0 = w.KineticEnergy() + w.ElasticEnergy();
  const int64_t steps = std::llround(duration / c.dt);
  EnergyError out{0.0, 0.0, 0};
  for (int64_t s = 0; s < steps; ++s) {
    w.Step();
    const double el = w.ElasticEnergy();
    const double err = std::abs(w.KineticEnergy() + el - e0) / e0;
    if (el > 0.0) {
      ++out.contact_steps;
      out.in_contact = std::max(out.in_contact, err);
    } else {
      out.free_flight = std::max(out.free_flight, err);
    }
  }
  return out;
}

TEST(EnergyConservationTest, ElasticFrictionlessSpheresInClosedSphere) {
  const double duration = 1e5 * 1e-4 / 50.0;  // 1e5 steps at tc/50
  const EnergyError coarse = MaxEnergyError(50.0, duration);
  const EnergyError fine = MaxEnergyError(100.0, duration);
  std::printf(
      "relative energy error, tc/50 (1e5 steps, %ld in contact): %.3e between contacts, "
      "%.3e during; tc/100: %.3e between, %.3e during; ratios %.2f, %.2f\n",
      static_cast<long>(coarse.contact_steps), coarse.free_flight, coarse.in_contact,
      fine.free_flight, fine.in_contact, coarse.free_flight / fine.free_flight,
      coarse.in_contact / fine.in_contact);
  EXPECT_GT(coarse.contact_steps, 1000);  // the spheres did collide, many times
  EXPECT_LT(coarse.free_flight, 1e-4);
  EXPECT_GT(coarse.free_flight / fine.free_flight, 3.0);
  EXPECT_LT(coarse.free_flight / fine.free_flight, 5.0);
  // While a spring is loaded the integrator's energy oscillates by O(dt^2) too.
  EXPECT_GT(coarse.in_contact / fine.in_contact, 3.0);
  EXPECT_LT(coarse.in_contact / fine.in_contact, 5.0);
}

}  // namespace
}  // namespace dem
