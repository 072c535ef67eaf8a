// Stability guards (an analyzer: reads the particles, never changes them). Checked every guard
// interval (a few hundred steps) by RunSimulation; a failure ends the job with kAborted and a
// message that names the cause, the value, the step and the simulated time, with a hint. A time
// step too large for the contact stiffness shows up as deep overlaps, non-finite values or runaway
// kinetic energy. A time step that resolves a contact by only a few steps (e.g. dt_fraction 3) can
// stay bounded in this linear model while getting e and tc wrong, so before the first step
// CheckResolution refuses fewer than min_steps_per_contact steps (the submission rule; demd run
// --unchecked-fidelity lowers it for the sweeps) and CheckCollision, always on, refuses a step at
// which a probed collision creates energy.
#pragma once

#include <cstdint>

#include "common/status.h"
#include "core/engine/particles.h"
#include "core/run/collision_probe.h"

namespace dem {

struct GuardLimits {
  double max_overlap_ratio = 0.2;   // overlap / pair mean diameter
  double max_kinetic_energy = 0.0;  // J; a bound no physical state of the scene reaches
  double escape_radius = 0.0;       // m; a centre beyond it has left the tumbler
  double dt_fraction = 50.0;        // tc / dt
  // Fewest steps per contact: every contact lasts tc, so this is a bound on dt_fraction. Measured
  // (tests/core/contact_law_test.cc), a binary collision with e = 0.87 rebounds, at the worst of 8
  // contact phases, with e = 0.8696 at tc/50, 0.896 at tc/10 and 1.06 at tc/3.
  double min_steps_per_contact = 10.0;
  double restitution = 0.87;  // the species' e, for the message of CheckCollision
};

class StabilityGuard {
 public:
  explicit StabilityGuard(const GuardLimits& limits) : limits_(limits) {}
  const GuardLimits& limits() const { return limits_; }

  // Before the first step: is the contact resolved by enough steps?
  Status CheckResolution(int64_t step, double time) const;
  // Before the first step, and not switched off by --unchecked-fidelity: does a head-on collision
  // integrated at the job's dt (core/run/collision_probe.h) lose energy, as every real one does?
  Status CheckCollision(const ProbedCollision& probe, int64_t step, double time) const;

  // `overlap_ratio`: the largest ratio since the last check; `kinetic_energy` of the bed.
  Status Check(const Particles& p, double overlap_ratio, double kinetic_energy, int64_t step,
               double time) const;

 private:
  GuardLimits limits_;
};

}  // namespace dem
