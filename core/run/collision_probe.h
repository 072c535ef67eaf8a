// A head-on collision of two free particles run through the engine itself (World: the pair kernel
// of core/engine/contact_law.h and the Velocity Verlet of core/engine/integrator.h at the job's
// dt), to measure what the discretised contact really does at a given time step. The exact contact
// rebounds with the species' restitution e after tc; a time step that resolves the contact by only
// a few steps gives another e, and below about three steps per contact e > 1: every collision then
// creates energy and the bed heats up while every other guard stays quiet (measured: dt = tc/2
// finished with 12x the kinetic energy of a resolved run, no overlap or escape). RunSimulation
// probes once before the first step and refuses to run when e > 1 at any phase, whatever the
// submission checks said; the measured e is stored in the result (/summary numerical_restitution),
// so every job says how well its time step resolves a collision.
#pragma once

#include "core/engine/species.h"
#include "core/engine/world.h"

namespace dem {

// Over kProbePhases collisions whose contact begins at evenly spaced fractions of a step: a
// coarse step's e depends on where in the step the contact starts (at tc/3 it ranges over
// 0.9-1.1), and a bed samples every phase.
constexpr int kProbePhases = 8;
struct ProbedCollision {
  double restitution = 0.0 / 0.0;      // relative normal speed after / before, mean over phases
  double max_restitution = 0.0 / 0.0;  // largest over the phases; NaN if one never parted
  double duration_s = 0.0 / 0.0;       // touching to parting (interpolated within a step), mean
};

// Times at which a signed gap (> 0 apart; `gap()` is read after every step) closes and opens again,
// interpolated within the step; after the opening `settle_steps` more steps are taken so that the
// velocities are those after the contact. Both are negative when that did not happen in
// `max_steps`.
struct ContactTimes {
  double closed_s = -1.0, opened_s = -1.0;
};
template <class Gap>
ContactTimes TimeContact(World& w, Gap&& gap, int max_steps = 200000, int settle_steps = 5) {
  ContactTimes c;
  double g_prev = gap(), t_prev = w.time();
  for (int s = 0; s < max_steps; ++s) {
    w.Step();
    const double g = gap();
    if (c.closed_s < 0.0 && g_prev > 0.0 && g <= 0.0)
      c.closed_s = t_prev + (w.time() - t_prev) * g_prev / (g_prev - g);
    if (c.closed_s >= 0.0 && g_prev <= 0.0 && g > 0.0) {
      c.opened_s = t_prev + (w.time() - t_prev) * (-g_prev) / (g - g_prev);
      for (int k = 0; k < settle_steps; ++k) w.Step();
      return c;
    }
    g_prev = g;
    t_prev = w.time();
  }
  return c;
}

// Two particles of diameters d1 and d2 meeting head on (no gravity, no walls) with the contact law
// of `species` at time step dt.
ProbedCollision ProbeHeadOnCollision(const Species& species, double d1, double d2, double dt);

}  // namespace dem
