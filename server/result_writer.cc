#include "server/result_writer.h"

#include "server/durable_file.h"
#include "server/failpoint.h"

#include <fcntl.h>
#include <hdf5.h>
#include <hdf5_hl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

namespace dem {
namespace {

// RAII for HDF5 identifiers; each kind has its own close function.
class H5Id {
 public:
  H5Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Id() {
    if (id_ >= 0) close_(id_);
  }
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
  // An empty list (a repeated field left empty) gets a null dataspace: h5py reads it as Empty.
  H5Id space(n > 0 ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_NULL), H5Sclose);
  H5Id a(H5Acreate2(obj, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (n > 0) H5Awrite(a, H5T_NATIVE_DOUBLE, v);
}
void AttrVector(hid_t obj, const char* name, const Eigen::Vector3d& v) {
  AttrVector(obj, name, v.data(), 3);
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
    chunk[0] = std::max<hsize_t>(
        1, std::min<hsize_t>(dims[0], 65536 / std::max<hsize_t>(1, total / dims[0])));
    H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(dcpl, 4);
  }
  hid_t ds = H5Dcreate2(parent, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (ds >= 0 && total > 0) H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  return ds;
}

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
  H5Id c(WriteDataset(g, "component", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {3}, comp_axis.data()),
         H5Dclose);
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
  H5Id vel(WriteDataset(g, "velocity", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nz, ny, nx, 3},
                        m.velocity.data()),
           H5Dclose);
  H5Id comp(WriteDataset(g, "compacity", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nz, ny, nx},
                         m.compacity.data()),
            H5Dclose);
  H5Id samp(
      WriteDataset(g, "samples", H5T_NATIVE_INT64, H5T_STD_I64LE, {nz, ny, nx}, m.samples.data()),
      H5Dclose);
  H5Id valid(WriteDataset(g, "valid", H5T_NATIVE_UINT8, H5T_STD_U8LE, {nz, ny, nx}, m.valid.data()),
             H5Dclose);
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

H5Id Group(hid_t parent, const std::string& name) {
  return H5Id(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
}

// A 1-D double dataset (Vectors: n x 3) with its units; false if it could not be written.
bool Doubles(hid_t parent, const char* name, const std::vector<double>& v, const char* units) {
  H5Id ds(WriteDataset(parent, name, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {v.size()}, v.data()),
          H5Dclose);
  if (!ds.ok()) return false;
  AttrString(ds, "units", units);
  return true;
}
bool Vectors(hid_t parent, const char* name, const std::vector<Eigen::Vector3d>& v,
             const char* units) {
  std::vector<double> flat;
  flat.reserve(3 * v.size());
  for (const Eigen::Vector3d& p : v) flat.insert(flat.end(), p.data(), p.data() + 3);
  H5Id ds(WriteDataset(parent, name, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {v.size(), 3}, flat.data()),
          H5Dclose);
  if (!ds.ok()) return false;
  AttrString(ds, "units", units);
  return true;
}

const char* EndName(TrajectoryEnd end) {
  switch (end) {
    case TrajectoryEnd::kCirculated: return "circulated";
    case TrajectoryEnd::kLeftField: return "left_field";
    case TrajectoryEnd::kMaxSteps: return "max_steps";
    case TrajectoryEnd::kMaxTime: return "max_time";
  }
  return "unknown";
}

Status WriteTrajectories(hid_t file, const Observables& o) {
  H5Id g = Group(file, "trajectories");
  if (!g.ok()) return Internal("cannot write /trajectories");
  AttrDouble(g, "height_above_wall_m", o.trajectory_height_m);
  AttrInt(g, "count", static_cast<int64_t>(o.trajectories.size()));
  for (size_t k = 0; k < o.trajectories.size(); ++k) {
    const Trajectory& t = o.trajectories[k];
    std::vector<double> flat;
    flat.reserve(3 * t.path.size());
    for (const Eigen::Vector3d& p : t.path) flat.insert(flat.end(), p.data(), p.data() + 3);
    const std::string name = std::to_string(k);
    H5Id ds(WriteDataset(g, name.c_str(), H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {t.path.size(), 3},
                         flat.data()),
            H5Dclose);
    if (!ds.ok()) return Internal("cannot write /trajectories/" + name);
    AttrString(ds, "units", "m");
    AttrVector(ds, "start", t.start);
    AttrDouble(ds, "displacement_m", t.displacement_m);
    AttrDouble(ds, "drift_m", t.drift_m);
    AttrDouble(ds, "circulation_time_s", t.circulation_time_s);
    AttrDouble(ds, "closure_m", t.closure_m);
    AttrString(ds, "end", EndName(t.end));
  }
  return Status::Ok();
}

// "y_0.035", "y_0", "y_-0.035"; a repeated plane gets its index appended.
std::string PlaneName(hid_t parent, double y, size_t index) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "y_%g", y);
  if (H5Lexists(parent, buf, H5P_DEFAULT) > 0) std::snprintf(buf, sizeof buf, "y_%g_%zu", y, index);
  return buf;
}

Status WriteTopography(hid_t file, const FlowingLayer& layer) {
  H5Id g = Group(file, "topography");
  if (!g.ok()) return Internal("cannot write /topography");
  AttrDouble(g, "centre_surface_z_m", layer.centre_surface_z_m);
  AttrDouble(g, "centre_lower_z_m", layer.centre_lower_z_m);
  AttrDouble(g, "centre_thickness_m", layer.centre_thickness_m);
  for (size_t k = 0; k < layer.planes.size(); ++k) {
    const Topography& t = layer.planes[k];
    const std::string name = PlaneName(g, t.plane_y_m, k);
    H5Id p = Group(g, name);
    if (!p.ok()) return Internal("cannot write /topography/" + name);
    AttrDouble(p, "plane_y_m", t.plane_y_m);
    if (!Doubles(p, "x", t.x_m, "m") || !Doubles(p, "surface_z", t.surface_z_m, "m") ||
        !Doubles(p, "lower_z", t.lower_z_m, "m"))
      return Internal("cannot write /topography/" + name);
  }
  return Status::Ok();
}

Status WriteWallLine(hid_t profiles, const char* name, const WallLineResult& w,
                     int64_t near_wall_snapshots) {
  H5Id g = Group(profiles, name);
  if (!g.ok()) return Internal(std::string("cannot write /profiles/") + name);
  const WallProfile& p = w.profile;
  AttrDouble(g, "line_angle_deg", p.angle_deg);
  AttrVector(g, "wall_point", p.line.wall_point);
  AttrVector(g, "inward", p.line.inward);
  AttrVector(g, "tangent", p.line.tangent);
  AttrDouble(g, "circle_radius_m", p.line.circle_radius_m);
  AttrDouble(g, "depth_m", WallLineOptions{}.depth_m);
  AttrDouble(g, "slip_extrapolated_m_s", p.slip.slip_m_s);
  AttrDouble(g, "shear_1_s", p.slip.shear_1_s);
  AttrInt(g, "fit_points", p.slip.points);
  AttrDouble(g, "slip_particles_m_s", w.particle_slip.slip_m_s);
  AttrInt(g, "slip_particles_count", w.particle_slip.count);
  AttrInt(g, "near_wall_snapshots", near_wall_snapshots);
  if (!Doubles(g, "distance", p.distance_m, "m") || !Doubles(g, "velocity", p.velocity_m_s, "m/s"))
    return Internal(std::string("cannot write /profiles/") + name);
  return Status::Ok();
}

Status WriteProfiles(hid_t file, const Observables& o) {
  H5Id g = Group(file, "profiles");
  if (!g.ok()) return Internal("cannot write /profiles");
  {
    const AngleOfRepose& a = o.bulk.angle;
    H5Id e = Group(g, "free_surface_equator");
    if (!e.ok()) return Internal("cannot write /profiles/free_surface_equator");
    AttrDouble(e, "plane_x_m", a.profile.plane_m);
    AttrDouble(e, "angle_deg", a.angle_deg);
    AttrDouble(e, "z0_m", a.z0_m);
    AttrDouble(e, "rms_residual_m", a.rms_residual_m);
    AttrInt(e, "fit_points", a.fit_points);
    if (!Doubles(e, "y", a.profile.coordinate_m, "m") || !Doubles(e, "z", a.profile.z_m, "m"))
      return Internal("cannot write /profiles/free_surface_equator");
  }
  {
    const StreamwiseProfile& sp = o.streamwise;
    H5Id st = Group(g, "streamwise");
    if (!st.ok()) return Internal("cannot write /profiles/streamwise");
    AttrDouble(st, "plane_y_m", sp.plane_y_m);
    AttrDouble(st, "depth_m", sp.depth_m);
    AttrDouble(st, "angle_deg", sp.angle_deg);
    if (!Doubles(st, "x", sp.x_m, "m") || !Doubles(st, "z", sp.z_m, "m") ||
        !Doubles(st, "streamwise", sp.streamwise_m_s, "m/s") ||
        !Vectors(st, "velocity", sp.velocity_m_s, "m/s"))
      return Internal("cannot write /profiles/streamwise");
  }
  if (o.wall_profiles_computed) {
    for (auto [name, line] : {std::pair{"wall_a", &o.wall_a}, std::pair{"wall_b", &o.wall_b},
                              std::pair{"wall_c", &o.wall_c}}) {
      Status s = WriteWallLine(g, name, *line, o.near_wall_snapshots);
      if (!s.ok()) return s;
    }
  }
  return Status::Ok();
}

// /band: the initial and the chosen snapshot of the tagged band on the x-z grid, with x and z
// attached as dimension scales as in /fields.
Status WriteBand(hid_t file, const BandDeformation& b) {
  H5Id g = Group(file, "band");
  if (!g.ok()) return Internal("cannot write /band");
  const hsize_t nz = b.nz, nx = b.nx;
  if (b.compacity.size() != nz * nx || b.initial_compacity.size() != nz * nx)
    return Internal("cannot write /band: compacity is not nz x nx");
  std::vector<double> xs(nx), zs(nz);
  for (hsize_t i = 0; i < nx; ++i) xs[i] = b.origin[0] + static_cast<double>(i) * b.spacing;
  for (hsize_t i = 0; i < nz; ++i) zs[i] = b.origin[1] + static_cast<double>(i) * b.spacing;
  H5Id x(WriteDataset(g, "x", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nx}, xs.data()), H5Dclose);
  H5Id z(WriteDataset(g, "z", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {nz}, zs.data()), H5Dclose);
  H5Id initial(WriteDataset(g, "initial_compacity", H5T_NATIVE_FLOAT, H5T_IEEE_F32LE, {nz, nx},
                            b.initial_compacity.data()),
               H5Dclose);
  H5Id comp(
      WriteDataset(g, "compacity", H5T_NATIVE_FLOAT, H5T_IEEE_F32LE, {nz, nx}, b.compacity.data()),
      H5Dclose);
  if (!x.ok() || !z.ok() || !initial.ok() || !comp.ok()) return Internal("cannot write /band");
  H5DSset_scale(x, "x");
  H5DSset_scale(z, "z");
  AttrString(x, "units", "m");
  AttrString(z, "units", "m");
  for (hid_t ds : {hid_t(initial), hid_t(comp)}) {
    H5DSattach_scale(ds, z, 0);
    H5DSattach_scale(ds, x, 1);
    AttrString(ds, "units", "1");
  }
  AttrDouble(initial, "time_s", b.initial_time_s);
  AttrDouble(comp, "time_s", b.time_s);
  AttrVector(g, "origin", b.origin, 2);
  AttrDouble(g, "spacing", b.spacing);
  AttrDouble(g, "x_min", b.x_min_m);
  AttrDouble(g, "x_max", b.x_max_m);
  AttrDouble(g, "tag_time_s", b.tag_time_s);
  AttrDouble(g, "initial_time_s", b.initial_time_s);
  AttrDouble(g, "time_s", b.time_s);
  AttrDouble(g, "circulations", b.circulations);
  AttrInt(g, "circulations_requested", b.circulations_requested);
  AttrDouble(g, "circulation_time_s", b.circulation_time_s);
  AttrDouble(g, "slab_half_width_m", b.slab_half_width_m);
  AttrInt(g, "tagged_particles", b.tagged_particles);
  AttrDouble(g, "interval_s", b.interval_s);
  AttrInt(g, "snapshots", b.snapshots);
  return Status::Ok();
}

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace

std::string XdmfPathFor(const std::string& result_path) {
  return std::filesystem::path(result_path).replace_extension(".xmf").string();
}

std::string XdmfText(const std::string& h5_file_name, const MeanFields& m) {
  // XDMF lists array dimensions slowest first, as the datasets are stored (z, y, x); origin and
  // spacing of ORIGIN_DXDYDZ follow the same order. Grid nodes are the cell centres.
  char dims[96], origin[160], spacing[96];
  std::snprintf(dims, sizeof dims, "%d %d %d", m.nz, m.ny, m.nx);
  std::snprintf(origin, sizeof origin, "%.17g %.17g %.17g", m.origin[2], m.origin[1], m.origin[0]);
  std::snprintf(spacing, sizeof spacing, "%.17g %.17g %.17g", m.spacing, m.spacing, m.spacing);
  const std::string file = XmlEscape(h5_file_name);
  auto attribute = [&](const char* name, const char* type, const char* number, int precision,
                       bool vector) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "      <Attribute Name=\"%s\" AttributeType=\"%s\" Center=\"Node\">\n"
                  "        <DataItem Dimensions=\"%s%s\" NumberType=\"%s\" Precision=\"%d\" "
                  "Format=\"HDF\">",
                  name, type, dims, vector ? " 3" : "", number, precision);
    return std::string(buf) + file + ":/fields/" + name + "</DataItem>\n      </Attribute>\n";
  };
  std::string x;
  x += "<?xml version=\"1.0\" ?>\n";
  x += "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  x += "<Xdmf Version=\"2.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n";
  x += "  <Domain>\n";
  x += "    <Grid Name=\"mean_fields\" GridType=\"Uniform\">\n";
  char time[64];
  std::snprintf(time, sizeof time, "%.9g", m.window_end_s);
  x += std::string("      <Time Value=\"") + time + "\"/>\n";
  x += std::string("      <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"") + dims + "\"/>\n";
  x += "      <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n";
  x += std::string(
           "        <DataItem Name=\"Origin\" Dimensions=\"3\" NumberType=\"Float\" "
           "Precision=\"8\" Format=\"XML\">") +
       origin + "</DataItem>\n";
  x += std::string(
           "        <DataItem Name=\"Spacing\" Dimensions=\"3\" NumberType=\"Float\" "
           "Precision=\"8\" Format=\"XML\">") +
       spacing + "</DataItem>\n";
  x += "      </Geometry>\n";
  x += attribute("compacity", "Scalar", "Float", 8, false);
  x += attribute("velocity", "Vector", "Float", 8, true);
  x += attribute("samples", "Scalar", "Int", 8, false);
  x += attribute("valid", "Scalar", "UChar", 1, false);
  x += "    </Grid>\n";
  x += "  </Domain>\n";
  x += "</Xdmf>\n";
  return x;
}

namespace {

Status WriteParticles(hid_t file, const RunOutput& out) {
  H5Id g(H5Gcreate2(file, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  const hsize_t n = out.diameter.size();
  auto vec3 = [&](const char* name, const std::vector<double>& a) {
    return H5Id(WriteDataset(g, name, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {n, 3}, a.data()),
                H5Dclose);
  };
  H5Id p = vec3("position", out.position);
  H5Id v = vec3("velocity", out.velocity);
  H5Id d(WriteDataset(g, "diameter", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, {n}, out.diameter.data()),
         H5Dclose);
  if (!p.ok() || !v.ok() || !d.ok()) return Internal("cannot write /particles");
  AttrString(p, "units", "m");
  AttrString(v, "units", "m/s");
  AttrString(d, "units", "m");
  if (out.angular_velocity.size() == 3 * n) {
    H5Id w = vec3("angular_velocity", out.angular_velocity);
    AttrString(w, "units", "rad/s");
  }
  return Status::Ok();
}

// /summary: counts, timings, the derived constants, and the scalar observables (NaN when not
// computed or undetermined). `complete` is written last: a reader that finds complete = 1 knows
// every other object is there.
void WriteSummary(hid_t file, const RunOutput& out) {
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
  AttrInt(sum, "threads", out.threads);
  AttrDouble(sum, "dt_s", out.dt);
  AttrDouble(sum, "kn_nominal_N_per_m", out.kn_nominal);
  AttrDouble(sum, "gamma_n_per_s", out.gamma_n);
  const Observables& ob = out.observables;
  AttrDouble(sum, "angle_of_repose_deg", ob.angle_of_repose_deg());
  AttrDouble(sum, "free_surface_z0_m", ob.bulk.angle.z0_m);
  AttrDouble(sum, "surface_speed_m_s", ob.surface_speed_m_s());
  AttrDouble(sum, "flowing_layer_thickness_m", ob.flowing_layer_thickness_m());
  AttrDouble(sum, "recirculation_time_s", ob.recirculation_time_s());
  AttrInt(sum, "recirculation_particles", ob.recirculation.particles);
  AttrInt(sum, "complete", 1);
}

// Everything of the result file into `tmp`.
Status WriteHdf5(const std::string& tmp, const v1::JobSpec& spec, const SimConfig& config,
                 const RunOutput& out, const Provenance* provenance) {
  H5Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) return Internal("cannot create HDF5 file " + tmp);
  AttrString(file, "format", "dem.v1.result");
  AttrInt(file, "format_version", 1);
  H5Id spec_group(H5Gcreate2(file, "spec", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  WriteSpecAttributes(spec_group, spec, "");
  if (provenance != nullptr && !WriteProvenance(file, *provenance))
    return Internal("cannot write /provenance in " + tmp);
  Status s = Status::Ok();
  if (config.outputs.final_particles && !out.position.empty()) s = WriteParticles(file, out);
  if (s.ok() && config.outputs.mean_fields && out.fields.nx > 0) s = WriteFields(file, out.fields);
  const Observables& ob = out.observables;
  if (s.ok() && ob.computed) {
    s = WriteProfiles(file, ob);
    if (s.ok() && config.outputs.trajectories) s = WriteTrajectories(file, ob);
    if (s.ok() && config.outputs.topography) s = WriteTopography(file, ob.bulk.flowing_layer);
  }
  if (s.ok() && config.outputs.band && ob.band_computed) s = WriteBand(file, ob.band);
  if (!s.ok()) return s;
  WriteSummary(file, out);
  if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) return Internal("cannot flush " + tmp);
  return Status::Ok();
}

// Next to the result and naming it by file name only, so the pair can be moved together.
Status WriteXdmf(const std::string& path, const MeanFields& fields) {
  const std::string xmf = XdmfPathFor(path);
  const std::string xmf_tmp = xmf + ".partial";
  {
    std::ofstream x(xmf_tmp, std::ios::trunc);
    x << XdmfText(std::filesystem::path(path).filename().string(), fields);
    x.close();
    if (!x) return Internal("cannot write " + xmf_tmp);
  }
  std::error_code ec;
  std::filesystem::rename(xmf_tmp, xmf, ec);
  if (ec) return Internal("cannot rename " + xmf_tmp + " to " + xmf + ": " + ec.message());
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
  if (Status s = WriteHdf5(tmp, spec, config, out, provenance); !s.ok()) {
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
  if (config.outputs.mean_fields && out.fields.nx > 0) return WriteXdmf(path, out.fields);
  return Status::Ok();
}

void InitHdf5ForProcess() {
  H5dont_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

}  // namespace dem
