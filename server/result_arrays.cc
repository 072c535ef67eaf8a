// /particles, /fields and /band: the arrays on particles and on the mean-field grid.
#include "server/result_groups.h"

#include <string>
#include <vector>

#include "server/hdf5_writer.h"

namespace dem {
namespace {

// Cell centres origin + i * spacing, i < n.
std::vector<double> Centres(double origin, double spacing, int n) {
  std::vector<double> c(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) c[static_cast<size_t>(i)] = origin + i * spacing;
  return c;
}

}  // namespace

Status WriteParticles(hid_t file, const RunOutput& out) {
  H5Id g = Group(file, "particles");
  const hsize_t n = out.diameter.size();
  if (out.particle_id.size() != n || out.position.size() != 3 * n || out.velocity.size() != 3 * n)
    return Internal("cannot write /particles: arrays of different lengths");
  H5Id id = Int64Coordinate(g, "id", out.particle_id, "1");
  H5Id component = ComponentCoordinate(g);
  H5Id p = DoubleArray(g, "position", {n, 3}, out.position.data(), "m");
  H5Id v = DoubleArray(g, "velocity", {n, 3}, out.velocity.data(), "m/s");
  H5Id d = DoubleArray(g, "diameter", {n}, out.diameter.data(), "m");
  if (!g.ok() || !AttachScales(p, {id, component}) || !AttachScales(v, {id, component}) ||
      !AttachScales(d, {id}))
    return Internal("cannot write /particles");
  if (out.angular_velocity.size() == 3 * n) {
    H5Id w = DoubleArray(g, "angular_velocity", {n, 3}, out.angular_velocity.data(), "rad/s");
    if (!AttachScales(w, {id, component})) return Internal("cannot write /particles");
  }
  return Status::Ok();
}

Status WriteWall(hid_t file, const RunOutput& out) {
  H5Id g = Group(file, "wall");
  const hsize_t n = out.wall_diameter.size();
  if (out.wall_position.size() != 3 * n) return Internal("cannot write /wall: arrays differ");
  H5Id index = IndexCoordinate(g, "index", n);
  H5Id component = ComponentCoordinate(g);
  H5Id p = DoubleArray(g, "position", {n, 3}, out.wall_position.data(), "m");
  H5Id d = DoubleArray(g, "diameter", {n}, out.wall_diameter.data(), "m");
  if (!g.ok() || !AttachScales(p, {index, component}) || !AttachScales(d, {index}))
    return Internal("cannot write /wall");
  AttrString(g, "frame",
             "the wall's own frame, which turns with the tumbler: turned by wall_angle_rad about "
             "+x, these are positions in the frame of /particles");
  AttrDouble(g, "wall_angle_rad", out.wall_angle_rad);
  AttrDouble(g, "backing_shell_radius_m", out.backing_shell_radius_m);
  AttrDouble(g, "largest_hole_m", out.wall_largest_hole_m);
  AttrVector(g, "largest_hole_position_m", out.wall_largest_hole_position, 3);
  return Status::Ok();
}

Status WriteFields(hid_t file, const MeanFields& m) {
  H5Id g = Group(file, "fields");
  const hsize_t nz = m.nz, ny = m.ny, nx = m.nx;
  H5Id x = Coordinate(g, "x", Centres(m.origin[0], m.spacing, m.nx), "m");
  H5Id y = Coordinate(g, "y", Centres(m.origin[1], m.spacing, m.ny), "m");
  H5Id z = Coordinate(g, "z", Centres(m.origin[2], m.spacing, m.nz), "m");
  H5Id c = ComponentCoordinate(g);
  H5Id vel = DoubleArray(g, "velocity", {nz, ny, nx, 3}, m.velocity.data(), "m/s");
  H5Id comp = DoubleArray(g, "compacity", {nz, ny, nx}, m.compacity.data(), "1");
  H5Id samp =
      WriteDataset(g, "samples", H5T_NATIVE_INT64, H5T_STD_I64LE, {nz, ny, nx}, m.samples.data());
  H5Id valid =
      WriteDataset(g, "valid", H5T_NATIVE_UINT8, H5T_STD_U8LE, {nz, ny, nx}, m.valid.data());
  if (!g.ok() || !AttachScales(vel, {z, y, x, c}) || !AttachScales(comp, {z, y, x}) ||
      !AttachScales(samp, {z, y, x}) || !AttachScales(valid, {z, y, x}))
    return Internal("cannot write /fields");
  AttrString(samp, "units", "1");
  AttrString(valid, "units", "1");
  for (hid_t ds : {hid_t(vel), hid_t(comp), hid_t(samp), hid_t(valid), hid_t(g)}) {
    AttrVector(ds, "origin", m.origin, 3);
    AttrDouble(ds, "spacing", m.spacing);
    AttrDouble(ds, "window_start_s", m.window_start_s);
    AttrDouble(ds, "window_end_s", m.window_end_s);
  }
  return Status::Ok();
}

Status WriteBand(hid_t file, const BandDeformation& b) {
  H5Id g = Group(file, "band");
  const hsize_t nz = b.nz, nx = b.nx;
  if (b.compacity.size() != nz * nx || b.initial_compacity.size() != nz * nx)
    return Internal("cannot write /band: compacity is not nz x nx");
  H5Id x = Coordinate(g, "x", Centres(b.origin[0], b.spacing, b.nx), "m");
  H5Id z = Coordinate(g, "z", Centres(b.origin[1], b.spacing, b.nz), "m");
  H5Id initial = WriteDataset(g, "initial_compacity", H5T_NATIVE_FLOAT, H5T_IEEE_F32LE, {nz, nx},
                              b.initial_compacity.data());
  H5Id comp =
      WriteDataset(g, "compacity", H5T_NATIVE_FLOAT, H5T_IEEE_F32LE, {nz, nx}, b.compacity.data());
  if (!g.ok() || !AttachScales(initial, {z, x}) || !AttachScales(comp, {z, x}))
    return Internal("cannot write /band");
  AttrString(initial, "units", "1");
  AttrString(comp, "units", "1");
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

}  // namespace dem
