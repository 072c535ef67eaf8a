// Writes one job's result as HDF5 (layout: docs/hdf5_layout.md). The file is written under a
// temporary name and renamed into place only when complete, so a killed job never leaves a file
// that looks valid; /summary carries complete = 1 as its last attribute.
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"
#include "core/run/run_simulation.h"
#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"
#include "server/provenance.h"

namespace dem {

// The root attribute `format_version`; docs/hdf5_layout.md says what changed in each.
constexpr int64_t kResultFormatVersion = 2;

// `spec` is the effective JobSpec (every optional field set), stored under /spec.
// Also writes XdmfPathFor(path) (server/xdmf.h; when the mean fields or the final particles are
// stored) so that ParaView opens them: written after the .h5 is in place, through its own .partial.
// `provenance`, when given, becomes /provenance.
Status WriteResultFile(const std::string& path, const v1::JobSpec& spec, const SimConfig& config,
                       const RunOutput& output, const Provenance* provenance = nullptr);

// Once per process, before any other HDF5 call: HDF5 prints no error stacks (every failure
// becomes a Status naming the file) and runs no exit handler, which would crash on a file whose
// close failed (a full disk); the kernel closes the descriptors.
void InitHdf5ForProcess();

}  // namespace dem
