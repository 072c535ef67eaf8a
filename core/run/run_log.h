// The log lines of one job: its derived constants at the start (MercuryDPM's habit: k_n and the
// damping computed once from tc and e, and written down), the collision probe, and a summary of the
// observables at the end.
#pragma once

#include <cstdint>

#include "core/run/collision_probe.h"
#include "core/run/run_simulation.h"
#include "core/scene/scene_builder.h"
#include "core/scene/sim_config.h"

namespace dem {

void LogJobStart(const SimConfig& config, const Scene& scene);
void LogProbe(const SimConfig& config, const ProbedCollision& probe);
void LogJobEnd(const RunOutput& out);

}  // namespace dem
