#include "server/result_writer.h"

#include <hdf5.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "core/scene/protocol.h"
#include "server/durable_file.h"
#include "server/failpoint.h"
#include "server/hdf5_writer.h"
#include "server/result_groups.h"
#include "server/xdmf.h"

namespace dem {
namespace {

// One attribute per JobSpec field, nested messages flattened as "outputs.grid_cell".
void WriteSpecAttributes(hid_t group, const google::protobuf::Message& msg,
                         const std::string& prefix) {
  using google::protobuf::FieldDescriptor;
  const auto* desc = msg.GetDescriptor();
  const auto* refl = msg.GetReflection();
  for (int i = 0; i < desc->field_count(); ++i) {
    const FieldDescriptor* f = desc->field(i);
    const std::string name = prefix + f->name();
    if (f->is_repeated()) {  // lists of numbers (seeds, planes) as 1-D attributes
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
        std::vector<double> values;
        for (int j = 0; j < refl->FieldSize(msg, f); ++j)
          values.push_back(refl->GetRepeatedDouble(msg, f, j));
        AttrVector(group, name.c_str(), values.data(), values.size());
      }
      continue;
    }
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_DOUBLE:
        AttrDouble(group, name.c_str(), refl->GetDouble(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_FLOAT:
        AttrDouble(group, name.c_str(), refl->GetFloat(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT64:
        AttrUInt(group, name.c_str(), refl->GetUInt64(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT32:
        AttrUInt(group, name.c_str(), refl->GetUInt32(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_INT64:
        AttrInt(group, name.c_str(), refl->GetInt64(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_INT32:
        AttrInt(group, name.c_str(), refl->GetInt32(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_BOOL:
        AttrInt(group, name.c_str(), refl->GetBool(msg, f) ? 1 : 0);
        break;
      case FieldDescriptor::CPPTYPE_STRING:
        AttrString(group, name.c_str(), refl->GetString(msg, f));
        break;
      case FieldDescriptor::CPPTYPE_ENUM:  // by name: "FIDELITY_FAST"
        AttrString(group, name.c_str(), refl->GetEnum(msg, f)->name());
        break;
      case FieldDescriptor::CPPTYPE_MESSAGE:
        WriteSpecAttributes(group, refl->GetMessage(msg, f), name + ".");
        break;
      default: break;
    }
  }
}

// /summary: counts, timings, the derived constants, and the scalar observables (NaN when not
// computed or undetermined). `complete` is written last: a reader that finds complete = 1 knows
// every other object is there.
void WriteSummary(hid_t file, const SimConfig& config, const RunOutput& out) {
  H5Id sum(H5Gcreate2(file, "summary", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  AttrInt(sum, "particle_count", out.particle_count);
  AttrInt(sum, "wall_particle_count", out.wall_particle_count);
  AttrInt(sum, "steps", out.steps);
  AttrDouble(sum, "simulated_time_s", out.simulated_time_s);
  AttrDouble(sum, "wall_time_s", out.wall_time_s);
  AttrDouble(sum, "particle_steps_per_second", out.particle_steps_per_second);
  AttrDouble(sum, "max_overlap_ratio", out.max_overlap_ratio);
  AttrDouble(sum, "kinetic_energy_J", out.kinetic_energy_j);
  AttrDouble(sum, "max_kinetic_energy_J", out.max_kinetic_energy_j);
  AttrDouble(sum, "max_centre_radius_m", out.max_centre_radius_m);
  AttrDouble(sum, "numerical_restitution", out.numerical_restitution);
  AttrDouble(sum, "numerical_restitution_max", out.numerical_restitution_max);
  AttrDouble(sum, "numerical_collision_time_s", out.numerical_collision_time_s);
  AttrDouble(sum, "settle_time_s", out.settle_time_s);
  AttrInt(sum, "settle_capped", out.settle_capped ? 1 : 0);
  AttrInt(sum, "bed_lattice_placement", out.lattice_placement ? 1 : 0);
  AttrInt(sum, "list_builds", out.list_builds);
  AttrDouble(sum, "final_skin_m", out.final_skin_m);
  AttrInt(sum, "threads", out.threads);
  AttrDouble(sum, "dt_s", out.dt);
  AttrDouble(sum, "kn_nominal_N_per_m", out.kn_nominal);
  AttrDouble(sum, "gamma_n_per_s", out.gamma_n);
  const Observables& ob = out.observables;
  AttrDouble(sum, "angle_of_repose_deg", ob.angle_of_repose_deg());
  AttrDouble(sum, "free_surface_z0_m", ob.bulk.angle.z0_m);
  AttrDouble(sum, "surface_speed_m_s", ob.surface_speed_m_s());
  AttrDouble(sum, "flowing_layer_thickness_m", ob.flowing_layer_thickness_m());
  const Recirculation& rc = ob.recirculation;
  AttrDouble(sum, "recirculation_time_s", ob.recirculation_time_s());
  AttrDouble(sum, "recirculation_time_se_s", rc.time_se_s);
  AttrString(sum, "recirculation_estimator", kRecirculationEstimator);
  AttrInt(sum, "recirculation_particles", rc.particles);
  AttrInt(sum, "recirculation_entries", rc.entries);
  AttrInt(sum, "recirculation_particles_entered", rc.particles_entered);
  AttrDouble(sum, "recirculation_window_s", rc.window_s);
  AttrDouble(sum, "recirculation_time_complete_trips_s", rc.complete_trips_time_s);
  AttrInt(sum, "recirculation_complete_trips_particles", rc.complete_trips_particles);
  // What sized the default windows before the run (core/scene/protocol.h), beside what was
  // measured.
  AttrDouble(sum, "estimated_circulation_time_s", EstimatedCirculationTime(config));
  AttrDouble(sum, "bed_smallest_diameter_m", out.bed_smallest_diameter_m);
  if (!out.wall_diameter.empty()) {
    AttrDouble(sum, "wall_largest_hole_m", out.wall_largest_hole_m);
    AttrDouble(sum, "backing_shell_radius_m", out.backing_shell_radius_m);
    AttrInt(sum, "particles_behind_wall", out.particles_behind_wall);
  }
  AttrInt(sum, "complete", 1);
}

// Which of the arrays that the XDMF view shows the file holds.
struct Stored {
  bool particles, fields;
};
Stored WhatIsStored(const SimConfig& config, const RunOutput& out) {
  return {config.outputs.final_particles && !out.position.empty(),
          config.outputs.mean_fields && out.fields.nx > 0};
}

XdmfContent ViewOf(const RunOutput& out, Stored stored) {
  XdmfContent c;
  if (stored.fields) c.fields = &out.fields;
  if (stored.particles) {
    c.particles = static_cast<int64_t>(out.diameter.size());
    c.angular_velocity = out.angular_velocity.size() == out.position.size();
    c.particles_time_s = out.simulated_time_s;
  }
  return c;
}

// Everything of the result file into `tmp`.
Status WriteHdf5(const std::string& tmp, const v1::JobSpec& spec, const SimConfig& config,
                 const RunOutput& out, const Provenance* provenance, Stored stored) {
  H5Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) return Internal("cannot create HDF5 file " + tmp);
  AttrString(file, "format", "dem.v1.result");
  AttrInt(file, "format_version", kResultFormatVersion);
  H5Id spec_group = Group(file, "spec");
  WriteSpecAttributes(spec_group, spec, "");
  if (provenance != nullptr &&
      !WriteProvenance(file, *provenance, ProvenanceStrings::kVariableUtf8))
    return Internal("cannot write /provenance in " + tmp);
  Status s = Status::Ok();
  if (stored.particles) s = WriteParticles(file, out);
  if (s.ok() && !out.wall_diameter.empty()) s = WriteWall(file, out);
  if (s.ok() && stored.fields) s = WriteFields(file, out.fields);
  const Observables& ob = out.observables;
  if (s.ok() && ob.computed) {
    s = WriteProfiles(file, ob);
    if (s.ok() && config.outputs.trajectories) s = WriteTrajectories(file, ob);
    if (s.ok() && config.outputs.topography) s = WriteTopography(file, ob.bulk.flowing_layer);
  }
  if (s.ok() && config.outputs.band && ob.band_computed) s = WriteBand(file, ob.band);
  if (!s.ok()) return s;
  WriteSummary(file, config, out);
  if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) return Internal("cannot flush " + tmp);
  return Status::Ok();
}

}  // namespace

Status WriteResultFile(const std::string& path, const v1::JobSpec& spec, const SimConfig& config,
                       const RunOutput& out, const Provenance* provenance) {
  const std::string tmp = path + ".partial";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  // Nothing that looks complete is left by a failure: the .partial goes, the target is untouched.
  errno = 0;
  const Stored stored = WhatIsStored(config, out);
  if (Status s = WriteHdf5(tmp, spec, config, out, provenance, stored); !s.ok()) {
    const int cause = errno;  // HDF5 leaves the failed system call's errno
    std::filesystem::remove(tmp, ec);
    return Internal("cannot write result " + path + ": " + s.message() +
                    (cause != 0 ? std::string(" (") + std::strerror(cause) + ")" : ""));
  }
  Failpoint("result-write");  // the .partial complete, not yet renamed
  if (!FsyncPath(tmp, false)) {
    std::filesystem::remove(tmp, ec);
    return Internal("cannot fsync " + tmp + ": " + std::strerror(errno));
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return Internal("cannot rename " + tmp + " to " + path + ": " + ec.message());
  }
  const std::string dir = std::filesystem::path(path).parent_path().string();
  if (!FsyncPath(dir.empty() ? "." : dir, true))
    return Internal("cannot fsync directory " + dir + ": " + std::strerror(errno));
  if (!stored.fields && !stored.particles) return Status::Ok();
  // Next to the result and naming it by file name only, so that the pair can move together.
  const std::string name = std::filesystem::path(path).filename().string();
  return WriteXdmfFile(XdmfPathFor(path), XdmfText(name, ViewOf(out, stored)));
}

void InitHdf5ForProcess() {
  H5dont_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

}  // namespace dem
