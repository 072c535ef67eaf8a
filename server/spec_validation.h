// The boundary between the wire and the engine: a dem.v1.JobSpec becomes a dem::SimConfig here and
// nowhere else. Every range the proto documents is checked once, and the first violation is
// reported as INVALID_ARGUMENT naming the field, its value and the allowed range.
#pragma once

#include <cstdint>

#include "common/status.h"
#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"

namespace dem {

struct ServerLimits {
  int64_t max_bed_particles = 2'000'000;
  int64_t max_wall_particles = 3'000'000;
  int hardware_threads = 1;  // threads = 0 resolves to this
  // Refuse collision times and dt fractions outside the stable region (core/scene/fidelity.h). Off
  // only for `demd run --unchecked-fidelity`, the stability sweep's way to find that region.
  bool check_fidelity = true;
};

StatusOr<SimConfig> SpecToConfig(const v1::JobSpec& spec, const ServerLimits& limits);

// The JobSpec with every optional field set to the value the engine uses (what /spec records).
// The cores of this machine (at least 1): a server's share of them per worker, `demd run`'s
// default.
int HardwareThreads();

v1::JobSpec EffectiveSpec(const SimConfig& config, const v1::JobSpec& spec);

}  // namespace dem
