#include "core/run/stability_guard.h"

#include <cmath>
#include <sstream>

namespace dem {
namespace {

Status Fail(const std::string& cause, int64_t step, double time, double dt_fraction) {
  std::ostringstream m;
  m << "unstable run: " << cause << " at step " << step << " (t = " << time
    << " s); the time step is probably too coarse for the contact stiffness: raise dt_fraction "
       "(now "
    << dt_fraction << ", the paper uses 50)";
  return Aborted(m.str());
}

}  // namespace

Status StabilityGuard::CheckResolution(int64_t step, double time) const {
  if (limits_.dt_fraction >= limits_.min_steps_per_contact) return Status::Ok();
  std::ostringstream c;
  c << "under-resolved contacts: a collision lasts tc = " << limits_.dt_fraction
    << " time steps, fewer than the " << limits_.min_steps_per_contact
    << " the spring-dashpot integration needs (coarser steps make collisions create energy)";
  return Fail(c.str(), step, time, limits_.dt_fraction);
}

Status StabilityGuard::CheckCollision(const ProbedCollision& probe, int64_t step,
                                      double time) const {
  if (std::isfinite(probe.max_restitution) && probe.max_restitution < 1.0) return Status::Ok();
  std::ostringstream c;
  if (!std::isfinite(probe.max_restitution)) {
    c << "a head-on collision integrated at this time step never parted";
  } else {
    c << "energy-creating contacts: a head-on collision integrated at this time step rebounds with "
         "e up to "
      << probe.max_restitution << " (mean " << probe.restitution
      << "; the material's restitution is " << limits_.restitution
      << "), so every collision adds energy";
  }
  return Fail(c.str(), step, time, limits_.dt_fraction);
}

Status StabilityGuard::Check(const Particles& p, double overlap_ratio, double kinetic_energy,
                             int64_t step, double time) const {
  const double dtf = limits_.dt_fraction;
  if (!std::isfinite(kinetic_energy)) return Fail("non-finite kinetic energy", step, time, dtf);
  const double escape2 = limits_.escape_radius * limits_.escape_radius;
  for (size_t i = 0; i < p.size(); ++i) {
    if (!p.x[i].allFinite() || !p.v[i].allFinite() || !p.w[i].allFinite()) {
      std::ostringstream c;
      c << "non-finite position or velocity of particle " << p.id[i];
      return Fail(c.str(), step, time, dtf);
    }
  }
  if (overlap_ratio > limits_.max_overlap_ratio) {
    std::ostringstream c;
    c << "overlap of " << overlap_ratio << " pair diameters (limit " << limits_.max_overlap_ratio
      << ")";
    return Fail(c.str(), step, time, dtf);
  }
  if (limits_.max_kinetic_energy > 0.0 && kinetic_energy > limits_.max_kinetic_energy) {
    std::ostringstream c;
    c << "runaway kinetic energy " << kinetic_energy << " J (physical bound "
      << limits_.max_kinetic_energy << " J)";
    return Fail(c.str(), step, time, dtf);
  }
  if (limits_.escape_radius > 0.0) {
    for (size_t i = 0; i < p.size(); ++i) {
      if (p.x[i].squaredNorm() > escape2) {
        std::ostringstream c;
        c << "particle " << p.id[i] << " escaped the tumbler (|x| = " << p.x[i].norm()
          << " m, limit " << limits_.escape_radius << " m)";
        return Fail(c.str(), step, time, dtf);
      }
    }
  }
  return Status::Ok();
}

}  // namespace dem
