#include "core/run/collision_probe.h"

#include <algorithm>
#include <cmath>

namespace dem {

namespace {

// One collision whose contact starts `phase` (0..1) of a step after a step boundary.
void Collide(const Species& species, double d1, double d2, double dt, double phase,
             double* restitution, double* duration) {
  WorldConfig c;
  c.species = species;
  c.dt = dt;
  c.gravity = Vec3::Zero();
  c.threads = 1;
  World w(c);
  // The linear spring-dashpot's e and tc do not depend on the impact speed; 0.5 m/s each way and a
  // gap of 1e-4 m (plus the phase) reach the contact within a few hundred steps at any dt allowed.
  const double v = 0.5;
  const double gap0 = 1e-4 + phase * 2.0 * v * dt;
  w.AddParticle(Vec3(-0.5 * d1 - 0.5 * gap0, 0, 0), Vec3(v, 0, 0), d1);
  w.AddParticle(Vec3(0.5 * d2 + 0.5 * gap0, 0, 0), Vec3(-v, 0, 0), d2);
  auto gap = [&]() {
    const Particles& p = w.particles();
    return (p.x[0] - p.x[1]).norm() - p.radius[0] - p.radius[1];
  };
  // Enough steps for the approach and ten collision times.
  const int max_steps =
      static_cast<int>(std::min(1e7, (gap0 + 10.0 * species.collision_time) / dt + 10.0));
  const ContactTimes t = TimeContact(w, gap, max_steps);
  if (t.opened_s < 0.0) return;
  const Particles& p = w.particles();
  const int first = p.id[0] == 0 ? 0 : 1;  // the arrays may have been sorted
  *restitution = (p.v[1 - first] - p.v[first])[0] / (2.0 * v);
  *duration = t.opened_s - t.closed_s;
}

}  // namespace

ProbedCollision ProbeHeadOnCollision(const Species& species, double d1, double d2, double dt) {
  ProbedCollision out;
  double e_sum = 0.0, t_sum = 0.0, e_max = 0.0;
  for (int k = 0; k < kProbePhases; ++k) {
    double e = 0.0 / 0.0, t = 0.0 / 0.0;
    Collide(species, d1, d2, dt, static_cast<double>(k) / kProbePhases, &e, &t);
    if (!std::isfinite(e)) return out;  // never parted: NaN
    e_sum += e;
    t_sum += t;
    e_max = std::max(e_max, e);
  }
  out.restitution = e_sum / kProbePhases;
  out.max_restitution = e_max;
  out.duration_s = t_sum / kProbePhases;
  return out;
}

}  // namespace dem
