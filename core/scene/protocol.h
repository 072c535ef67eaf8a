// How long a job rotates before it samples (warm-up) and while it samples, when its spec leaves
// that open: derived from the scene's estimated circulation time, so that a slow or a deep bed gets
// the window its observables need (docs/protocol.md: the rule and the runs it rests on).
//
// The circulation time is estimated before the run from the geometry alone. A particle at the
// wall rides the static bed through the arc that the flat free surface cuts from the equatorial
// section, 2 acos(-z_s / R) with z_s the surface height that `fill` gives, at the wall's speed
// omega, then runs down the flowing layer. The renewal estimate that /summary reports (N W / E,
// core/analysis/recirculation.h) counts every bed particle, those near the poles and deep in the
// bed too, and is kCirculationFactor times that arc time on bench-4mm (measured, docs/protocol.md).
// The estimate only sizes windows; the measured time is what the band and /summary use.
#pragma once

#include "core/scene/sim_config.h"

namespace dem {

// Measured renewal recirculation time / (bed arc at the wall / omega): bench-4mm, fill 0.3,
// 15 rpm, fast preset, two seeds, 2-revolution windows: 2.834 s / 1.646 s.
inline constexpr double kCirculationFactor = 1.72;

// Rotation before sampling, in circulations and at least kMinWarmupRevolutions: from a settled
// bed, the flow's kinetic energy and angle of repose reach their plateau within this
// (docs/protocol.md).
inline constexpr double kWarmupCirculations = 1.0;
inline constexpr double kMinWarmupRevolutions = 0.5;
// A window long enough for the band's circulations with this margin on the estimate (the band is
// shown after n measured circulations; a window shorter than that shows fewer).
inline constexpr double kBandWindowMargin = 1.25;
inline constexpr double kMinSampleRevolutions = 1.0;

// Height of the flat free surface of a settled bed filling `fill` of a sphere of radius 1 (the
// centre at 0): the cap of volume fraction fill.
double FillSurfaceHeight(double fill);

// Estimated renewal recirculation time of the scene, s: kCirculationFactor times the arc of the
// equatorial section under the flat surface at `fill`, over omega.
double EstimatedCirculationTime(const SimConfig& config);

// The defaults for a spec that sets neither: warm-up kWarmupCirculations estimated circulations
// (at least kMinWarmupRevolutions); sampling long enough for band_circulations circulations with
// kBandWindowMargin when the band is on (at least kMinSampleRevolutions).
double DefaultWarmupRevolutions(const SimConfig& config);
double DefaultSampleRevolutions(const SimConfig& config);

}  // namespace dem
