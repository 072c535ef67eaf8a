// The groups of the result file (docs/hdf5_layout.md), each written into an open file by
// server/result_writer.cc: the gridded ones (result_arrays.cc) and the observables
// (result_observables.cc). Every dataset carries `units` and has a dimension scale on each axis.
#pragma once

#include <hdf5.h>

#include "common/status.h"
#include "core/analysis/observables.h"
#include "core/run/run_simulation.h"

namespace dem {

// /particles: position, velocity, angular_velocity, diameter, along the particle ids.
Status WriteParticles(hid_t file, const RunOutput& out);
// /wall (rough walls): the wall spheres' positions (tumbler frame) and diameters along their index.
Status WriteWall(hid_t file, const RunOutput& out);
// /fields: the mean fields on (z, y, x) cell centres.
Status WriteFields(hid_t file, const MeanFields& m);
// /band: the tagged band's compacity on (z, x) cell centres.
Status WriteBand(hid_t file, const BandDeformation& b);

// /profiles: the free surface at the equator, the streamwise profile, the near-wall lines.
Status WriteProfiles(hid_t file, const Observables& o);
// /trajectories: one row per seed, paths padded with NaN to the longest.
Status WriteTrajectories(hid_t file, const Observables& o);
// /topography: one group per plane y.
Status WriteTopography(hid_t file, const FlowingLayer& layer);

}  // namespace dem
