// One job from validated config to a checksummed HDF5 file. Both demd's workers and `demd run` call
// this, so a foreground run is exactly what a queued job does.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "common/status.h"
#include "core/run/run_simulation.h"
#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"

namespace dem {

struct ResultFileInfo {
  int64_t size_bytes = 0;
  std::string sha256;
  int64_t particle_count = 0;
  int64_t wall_particle_count = 0;
};

// Checks first that `out_path` can be written (an unwritable place fails the job before any
// computation, naming the path and the cause). `resume`: a checkpoint of this job to continue
// from (RunSimulation), or null. `writing` is called when the result write begins.
StatusOr<ResultFileInfo> RunJobToFile(const v1::JobSpec& spec, const SimConfig& config,
                                      const std::string& out_path, RunObserver* observer,
                                      Archive* resume = nullptr,
                                      const std::function<void()>& writing = {});

// Whether a file can be created at `path` (tried with `path`.partial, then removed).
Status CheckWritable(const std::string& path);

}  // namespace dem
