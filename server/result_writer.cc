#include "server/result_writer.h"

#include <hdf5.h>
#include <hdf5_hl.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

namespace dem {
namespace {

// RAII for HDF5 identifiers; each kind has its own close function.
class H5Id {
 public:
  H5Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Id() { if (id_ >= 0) close_(id_); }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  operator hid_t() const { return id_; }  // NOLINT: used as the C handle
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

void AttrDouble(hid_t obj, const char* name, double v) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id a(H5Acreate2(obj, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
}
void AttrInt(hid_t obj, const char* name, int64_t v) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id a(H5Acreate2(obj, name, H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a, H5T_NATIVE_INT64, &v);
}
void AttrUInt(hid_t obj, const char* name, uint64_t v) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id a(H5Acreate2(obj, name, H5T_NATIVE_UINT64, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a, H5T_NATIVE_UINT64, &v);
}
void AttrString(hid_t obj, const char* name, const std::string& v) {
  H5Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, v.empty() ? 1 : v.size());
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id a(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  std::string buf = v.empty() ? std::string(1, '\0') : v;
  H5Awrite(a, type, buf.data());
}
void AttrVector(hid_t obj, const char* name, const double* v, hsize_t n) {
  H5Id space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  H5Id a(H5Acreate2(obj, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a, H5T_NATIVE_DOUBLE, v);
}

// Chunked + deflated for the big arrays; contiguous would be fine too, but fields compress well.
hid_t WriteDataset(hid_t parent, const char* name, hid_t mem_type, hid_t file_type,
                   const std::vector<hsize_t>& dims, const void* data) {
  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total >= 4096) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 65536 / std::max<hsize_t>(1, total / dims[0])));
    H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(dcpl, 4);
  }
  hid_t ds = H5Dcreate2(parent, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (ds >= 0 && total > 0) H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  return ds;
}

// One attribute per JobSpec field, nested messages flattened as "outputs.grid_cell".
void WriteSpecAttributes(hid_t group, const google::protobuf::Message& msg, const std::string& prefix) {
  using google::protobuf::FieldDescriptor;
  const auto* desc = msg.GetDescriptor();
  const auto* refl = msg.GetReflection();
  for (int i = 0; i < desc->field_count(); ++i) {
    const FieldDescriptor* f = desc->field(i);
    const std::string name = prefix + f->name();
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_DOUBLE: AttrDouble(group, name.c_str(), refl->GetDouble(msg, f)); break;
      case FieldDescriptor::CPPTYPE_FLOAT: AttrDouble(group, name.c_str(), refl->GetFloat(msg, f)); break;
      case FieldDescriptor::CPPTYPE_UINT64: AttrUInt(group, name.c_str(), refl->GetUInt64(msg, f)); break;
      case FieldDescriptor::CPPTYPE_UINT32: AttrUInt(group, name.c_str(), refl->GetUInt32(msg, f)); break;
      case FieldDescriptor::CPPTYPE_INT64: AttrInt(group, name.c_str(), refl->GetInt64(msg, f)); break;
      case FieldDescriptor::CPPTYPE_INT32: AttrInt(group, name.c_str(), refl->GetInt32(msg, f)); break;
      case FieldDescriptor::CPPTYPE_BOOL: AttrInt(group, name.c_str(), refl->GetBool(msg, f) ? 1 : 0); break;
      case FieldDescriptor::CPPTYPE_STRING: AttrString(group, name.c_str(), refl->GetString(msg, f)); break;
      case FieldDescriptor::CPPTYPE_MESSAGE:
        WriteSpecAttributes(group, refl->GetMessage(msg, f), name + ".");
        break;
      default: break;
    }
  }
}

Status WriteFields(hid_t file, const MeanFields& m) {
  H5Id g(H5Gcreate2(file, "fields", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  const hsize_t nz = m.nz, ny = m.ny, nx = m.nx;
  // Coordinates of cell centres, attached as dimension scales so xarray/netCDF readers label axes.
  std::vector<double> coords[3];
  const int n[3] = {m.nx, m.ny, m.nz};
  for (int a = 0; a < 3; ++a) {
    coords[a].resize(n[a]);
    for (int i = 0; i < n[a]; ++i) coords[a][i] = m.origin[a] + i * m.spacing;
  }
  H5Id x(WriteDataset(g, "x", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nx}, coords[0].data()), H5Dclose);
  H5Id y(WriteDataset(g, "y", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {ny}, coords[1].data()), H5Dclose);
  H5Id z(WriteDataset(g, "z", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nz}, coords[2].data()), H5Dclose);
  std::vector<double> comp_axis = {0, 1, 2};
  H5Id c(WriteDataset(g, "component", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {3}, comp_axis.data()), H5Dclose);
  H5DSset_scale(x, "x");
  H5DSset_scale(y, "y");
  H5DSset_scale(z, "z");
  H5DSset_scale(c, "component");
  for (hid_t s : {hid_t(x), hid_t(y), hid_t(z)}) AttrString(s, "units", "m");

  auto decorate = [&](hid_t ds, bool vector, const char* units) {
    H5DSattach_scale(ds, z, 0);
    H5DSattach_scale(ds, y, 1);
    H5DSattach_scale(ds, x, 2);
    if (vector) H5DSattach_scale(ds, c, 3);
    AttrVector(ds, "origin", m.origin, 3);
    AttrDouble(ds, "spacing", m.spacing);
    AttrDouble(ds, "window_start_s", m.window_start_s);
    AttrDouble(ds, "window_end_s", m.window_end_s);
    AttrString(ds, "units", units);
  };
  H5Id vel(WriteDataset(g, "velocity", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nz, ny, nx, 3}, m.velocity.data()),
           H5Dclose);
  H5Id comp(WriteDataset(g, "compacity", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nz, ny, nx}, m.compacity.data()),
            H5Dclose);
  H5Id samp(WriteDataset(g, "samples", H5T_NATIVE_INT64, H5T_STD_I64LE, {nz, ny, nx}, m.samples.data()),
            H5Dclose);
  H5Id valid(WriteDataset(g, "valid", H5T_NATIVE_UINT8, H5T_STD_U8LE, {nz, ny, nx}, m.valid.data()), H5Dclose);
  if (!vel.ok() || !comp.ok() || !samp.ok() || !valid.ok()) return Internal("cannot write /fields");
  decorate(vel, true, "m/s");
  decorate(comp, false, "1");
  decorate(samp, false, "1");
  decorate(valid, false, "1");
  AttrVector(g, "origin", m.origin, 3);
  AttrDouble(g, "spacing", m.spacing);
  AttrDouble(g, "window_start_s", m.window_start_s);
  AttrDouble(g, "window_end_s", m.window_end_s);
  return Status::Ok();
}

}  // namespace

Status WriteResultFile(const std::string& path, const v1::JobSpec& spec, const SimConfig& config,
                       const RunOutput& out) {
  const std::string tmp = path + ".partial";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  {
    H5Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) return Internal("cannot create HDF5 file " + tmp);
    AttrString(file, "format", "dem.v1.result");
    AttrInt(file, "format_version", 1);

    H5Id spec_group(H5Gcreate2(file, "spec", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    WriteSpecAttributes(spec_group, spec, "");

    if (config.outputs.final_particles && !out.position.empty()) {
      H5Id g(H5Gcreate2(file, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
      const hsize_t n = out.diameter.size();
      H5Id p(WriteDataset(g, "position", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {n, 3}, out.position.data()), H5Dclose);
      H5Id v(WriteDataset(g, "velocity", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {n, 3}, out.velocity.data()), H5Dclose);
      H5Id d(WriteDataset(g, "diameter", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {n}, out.diameter.data()), H5Dclose);
      if (!p.ok() || !v.ok() || !d.ok()) return Internal("cannot write /particles");
      AttrString(p, "units", "m");
      AttrString(v, "units", "m/s");
      AttrString(d, "units", "m");
      if (out.angular_velocity.size() == 3 * n) {
        H5Id w(WriteDataset(g, "angular_velocity", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {n, 3},
                            out.angular_velocity.data()), H5Dclose);
        AttrString(w, "units", "rad/s");
      }
    }
    if (config.outputs.mean_fields && out.fields.nx > 0) {
      Status s = WriteFields(file, out.fields);
      if (!s.ok()) return s;
    }

    H5Id sum(H5Gcreate2(file, "summary", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    AttrInt(sum, "particle_count", out.particle_count);
    AttrInt(sum, "wall_particle_count", out.wall_particle_count);
    AttrInt(sum, "steps", out.steps);
    AttrDouble(sum, "simulated_time_s", out.simulated_time_s);
    AttrDouble(sum, "wall_time_s", out.wall_time_s);
    AttrDouble(sum, "particle_steps_per_second", out.particle_steps_per_second);
    AttrDouble(sum, "max_overlap_ratio", out.max_overlap_ratio);
    AttrDouble(sum, "kinetic_energy_J", out.kinetic_energy_j);
    AttrDouble(sum, "settle_time_s", out.settle_time_s);
    AttrInt(sum, "threads", out.threads);
    AttrDouble(sum, "dt_s", out.dt);
    AttrDouble(sum, "kn_nominal_N_per_m", out.kn_nominal);
    AttrDouble(sum, "gamma_n_per_s", out.gamma_n);
    // Written last: a reader that finds complete = 1 knows every other object is there.
    AttrInt(sum, "complete", 1);
    if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) return Internal("cannot flush " + tmp);
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Internal("cannot rename " + tmp + " to " + path + ": " + ec.message());
  return Status::Ok();
}

}  // namespace dem
