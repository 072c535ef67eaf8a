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

struct RunJobOptions {
  std::string job_id = "run";     // for /provenance
  int64_t resumes = 0;            // for /provenance: resumes of the job so far
  Archive* resume = nullptr;      // a checkpoint of this job to continue from, or null
  std::function<void()> writing;  // called when the result write begins
};

// Checks first that `out_path` can be written (an unwritable place fails the job before any
// computation, naming the path and the cause), runs the job and writes its result with
// /provenance.
StatusOr<ResultFileInfo> RunJobToFile(const v1::JobSpec& spec, const SimConfig& config,
                                      const std::string& out_path, RunObserver* observer,
                                      const RunJobOptions& options = {});

// Whether a file can be created at `path` (tried with `path`.partial, then removed).
Status CheckWritable(const std::string& path);

}  // namespace dem
