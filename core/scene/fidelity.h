// Numerical fidelity of a job: the collision time tc (the contact stiffness; steps per simulated
// second scale as 1/tc) and the steps per collision, dt_fraction = tc / dt. Together they set the
// cost of a job and its accuracy. This file holds
//  - the presets the service offers (`fidelity` in the JobSpec), chosen from the front measured by
//    bench/fidelity_sweep.py (bench/RESULTS.md): reference tc = 1e-4 s, tc/50 (the paper);
//    balanced the same stiffness at tc/10 (5x fewer steps); fast tc = 5e-4 s at tc/10 (25x fewer
//    steps, 14-16x quicker). At a given cost, coarser steps moved the observables less than softer
//    contacts did (fast's former tc = 1e-3 s, tc/20 shifted the rough-wall angle of repose by
//    0.95 deg, tc = 5e-4 s, tc/10 by 0.57 deg). At tc/10 a collision rebounds with e = 0.870 on
//    average over the contact phases and 0.896 at the worst phase, for 0.87 (ContactLawTest);
//  - the stability region, checked when a job is submitted: a setting outside it is refused with
//    the nearest setting inside, rather than queued to fail (or worse, to finish with wrong
//    numbers).
//
// Two limits, both from the contact law (core/engine/contact_law.h):
//  - dt_fraction >= kMinStepsPerContact. Velocity Verlet stays bounded down to about 1.6 steps per
//    contact, but the restitution drifts, by an amount that depends on where in a step the contact
//    starts (core/run/collision_probe.h, 8 phases): worst phase e = 0.8696 at tc/50, 0.896 at
//    tc/10, 0.97 at tc/4, 1.06 at tc/3 (some collisions create energy; the engine refuses that
//    whatever was submitted), and at tc/2 the mean is 1.03. Ten steps keep every phase within 3%.
//  - the peak overlap of the hardest impact the scene can produce stays below kMaxPeakOverlap of
//    the smallest diameter. An undamped contact of approach speed v reaches delta = v tc / pi, and
//    no particle in the tumbler hits anything faster than v_max = sqrt(2 g D) + omega R (a fall
//    across the whole diameter D plus the wall speed), so tc <= kMaxPeakOverlap pi d_min / v_max.
//    The runtime guard stops a job at an overlap of 0.2 diameters, the same figure, but v_max is a
//    worst case that a 30%-full tumbler never produces (its fastest particles run down the free
//    surface at a few tenths of m/s), so the real peak overlaps stay several times below it. The
//    stability sweep (bench/stability_sweep.py) measured where runs really break.
#pragma once

#include <string>

#include "common/status.h"
#include "core/scene/sim_config.h"

namespace dem {

enum class FidelityPreset { kReference, kBalanced, kFast };

struct NumericalSetting {
  double collision_time = 1e-4;  // s
  double dt_fraction = 50.0;
};

constexpr double kMinStepsPerContact = 10.0;
constexpr double kMaxPeakOverlap = 0.2;  // of the smallest diameter, for the hardest impact

NumericalSetting PresetSetting(FidelityPreset preset);
// The preset for a scene (geometry, d, rpm and polydispersity set): its collision time capped at
// the scene's largest stable one rounded down to two digits, so that a preset is never refused (a
// 1 mm bed's fast preset gets stiffer contacts than a 4 mm bed's).
NumericalSetting PresetSetting(FidelityPreset preset, const SimConfig& scene);
const char* PresetName(FidelityPreset preset);

// Fastest impact speed the scene can produce, m/s (see above).
double MaxImpactSpeed(const SimConfig& c);
// Largest stable collision time of the scene, s.
double MaxStableCollisionTime(const SimConfig& c);

// OK, or InvalidArgument naming the field, why the setting is unstable, and the nearest stable
// setting (the other knob kept as given).
Status CheckFidelity(const SimConfig& c);

}  // namespace dem
