// The boundary between the wire and the engine: a dem.v1.JobSpec becomes a dem::SimConfig here and
// nowhere else. Every range the proto documents is checked once, and every violation is reported
// at once as INVALID_ARGUMENT: each names the field, its value and the allowed range, in the
// message and as Status::violations() (google.rpc.BadRequest on the wire).
#pragma once

#include <cstdint>
#include <vector>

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

// INVALID_ARGUMENT carrying `violations`: the message is the one description, or "N fields are
// invalid: " and all of them; OK when there is none.
Status InvalidSpec(std::vector<FieldViolation> violations);

StatusOr<SimConfig> SpecToConfig(const v1::JobSpec& spec, const ServerLimits& limits);

// The JobSpec with every optional field set to the value the engine uses (what /spec records).
// The CPUs this process was granted (server/available_cpus.h: affinity mask, OMP_NUM_THREADS,
// SLURM_CPUS_PER_TASK; at least 1): a server's share of them per worker, `demd run`'s default.
int HardwareThreads();

v1::JobSpec EffectiveSpec(const SimConfig& config, const v1::JobSpec& spec);

}  // namespace dem
