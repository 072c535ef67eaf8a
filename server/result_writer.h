// Writes one job's result as HDF5 (layout: docs/hdf5_layout.md). The file is written under a
// temporary name and renamed into place only when complete, so a killed job never leaves a file that
// looks valid; /summary carries complete = 1 as its last attribute.
#pragma once

#include <string>

#include "core/run.h"
#include "core/sim_config.h"
#include "core/status.h"
#include "dem/v1/dem.pb.h"

namespace dem {

// `spec` is the effective JobSpec (every optional field set), stored under /spec.
Status WriteResultFile(const std::string& path, const v1::JobSpec& spec, const SimConfig& config,
                       const RunOutput& output);

}  // namespace dem
