// The XDMF view of a result (`result.xmf` next to `result.h5`, docs/hdf5_layout.md "XDMF"), for
// ParaView: the mean fields as a 3DCoRectMesh and the final particles as a Polyvertex, both
// reading their arrays from the .h5, which the view names by file name only.
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"
#include "core/analysis/mean_fields.h"

namespace dem {

// What the .h5 holds of the view's content.
struct XdmfContent {
  const MeanFields* fields = nullptr;  // /fields, when stored
  int64_t particles = 0;               // rows of /particles; 0 when not stored
  bool angular_velocity = false;       // /particles/angular_velocity is stored
  double particles_time_s = 0.0;       // simulated time of the final particles
};

// `result.h5` -> `result.xmf`, in the same directory.
std::string XdmfPathFor(const std::string& result_path);

// The view of a result file named `h5_file_name` (no directory: the .xmf sits next to it). Fields:
// nodes at the cell centres (ORIGIN_DXDYDZ geometry) with compacity, velocity, samples and valid;
// particles: position as XYZ geometry with velocity, angular_velocity, diameter and id.
std::string XdmfText(const std::string& h5_file_name, const XdmfContent& content);

// `text` (a view XdmfText wrote, for whatever file name) naming `h5_file_name` instead: the same
// view of the same file stored under another name.
std::string WithHdf5FileName(const std::string& text, const std::string& h5_file_name);

// Writes `text` to `xmf_path` through its own .partial, renamed into place.
Status WriteXdmfFile(const std::string& xmf_path, const std::string& text);
// The view at `xmf_path`; NOT_FOUND when there is none (a result without fields or particles).
StatusOr<std::string> ReadXdmfFile(const std::string& xmf_path);

}  // namespace dem
