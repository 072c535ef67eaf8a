// /profiles, /trajectories and /topography: the observables derived from the mean fields.
#include "server/result_groups.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "server/hdf5_writer.h"

namespace dem {
namespace {

void AttrVector(hid_t obj, const char* name, const Eigen::Vector3d& v) {
  dem::AttrVector(obj, name, v.data(), 3);
}

// 1-D doubles along `axis`; false if they could not be written.
bool Along(hid_t parent, hid_t axis, const char* name, const std::vector<double>& v,
           const char* units) {
  return AttachScales(DoubleArray(parent, name, {v.size()}, v.data(), units), {axis});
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

// "y_0.035", "y_0", "y_-0.035"; a repeated plane gets its index appended.
std::string PlaneName(hid_t parent, double y, size_t index) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "y_%g", y);
  if (H5Lexists(parent, buf, H5P_DEFAULT) > 0) std::snprintf(buf, sizeof buf, "y_%g_%zu", y, index);
  return buf;
}

Status WriteWallLine(hid_t profiles, const char* name, const WallLineResult& w,
                     int64_t near_wall_snapshots) {
  H5Id g = Group(profiles, name);
  const WallProfile& p = w.profile;
  H5Id distance = Coordinate(g, "distance", p.distance_m, "m");
  if (!g.ok() || !Along(g, distance, "velocity", p.velocity_m_s, "m/s"))
    return Internal(std::string("cannot write /profiles/") + name);
  AttrDouble(g, "line_angle_rad", p.angle_deg * M_PI / 180.0);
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
  return Status::Ok();
}

Status WriteFreeSurface(hid_t profiles, const AngleOfRepose& a) {
  H5Id e = Group(profiles, "free_surface_equator");
  H5Id y = Coordinate(e, "y", a.profile.coordinate_m, "m");
  if (!e.ok() || !Along(e, y, "z", a.profile.z_m, "m"))
    return Internal("cannot write /profiles/free_surface_equator");
  AttrDouble(e, "plane_x_m", a.profile.plane_m);
  AttrDouble(e, "angle_deg", a.angle_deg);
  AttrDouble(e, "z0_m", a.z0_m);
  AttrDouble(e, "rms_residual_m", a.rms_residual_m);
  AttrInt(e, "fit_points", a.fit_points);
  return Status::Ok();
}

Status WriteStreamwise(hid_t profiles, const StreamwiseProfile& sp) {
  H5Id st = Group(profiles, "streamwise");
  H5Id x = Coordinate(st, "x", sp.x_m, "m");
  H5Id component = ComponentCoordinate(st);
  if (!st.ok() || !Along(st, x, "z", sp.z_m, "m") ||
      !Along(st, x, "streamwise", sp.streamwise_m_s, "m/s") ||
      !AttachScales(
          DoubleArray(st, "velocity", {sp.velocity_m_s.size(), 3}, Flat(sp.velocity_m_s), "m/s"),
          {x, component}))
    return Internal("cannot write /profiles/streamwise");
  AttrDouble(st, "plane_y_m", sp.plane_y_m);
  AttrDouble(st, "depth_m", sp.depth_m);
  AttrDouble(st, "angle_deg", sp.angle_deg);
  return Status::Ok();
}

}  // namespace

Status WriteProfiles(hid_t file, const Observables& o) {
  H5Id g = Group(file, "profiles");
  if (!g.ok()) return Internal("cannot write /profiles");
  if (Status s = WriteFreeSurface(g, o.bulk.angle); !s.ok()) return s;
  if (Status s = WriteStreamwise(g, o.streamwise); !s.ok()) return s;
  if (o.wall_profiles_computed) {
    for (auto [name, line] : {std::pair{"wall_a", &o.wall_a}, std::pair{"wall_b", &o.wall_b},
                              std::pair{"wall_c", &o.wall_c}}) {
      Status s = WriteWallLine(g, name, *line, o.near_wall_snapshots);
      if (!s.ok()) return s;
    }
  }
  return Status::Ok();
}

// Rows in seed order, so that xarray's `trajectory` axis is outputs.trajectory_seeds_x's order;
// paths shorter than the longest end in NaN (`length` says where).
Status WriteTrajectories(hid_t file, const Observables& o) {
  H5Id g = Group(file, "trajectories");
  const std::vector<Trajectory>& ts = o.trajectories;
  const hsize_t k = ts.size();
  size_t points = 0;
  for (const Trajectory& t : ts) points = std::max(points, t.path.size());
  const double nan = std::nan("");
  std::vector<double> path(k * points * 3, nan), time(k * points, nan), start;
  std::vector<double> displacement, drift, circulation, closure;
  std::vector<int64_t> length;
  std::vector<std::string> end;
  for (size_t r = 0; r < k; ++r) {
    const Trajectory& t = ts[r];
    std::copy(Flat(t.path), Flat(t.path) + 3 * t.path.size(),
              path.begin() + static_cast<ptrdiff_t>(r * points * 3));
    std::copy(t.time_s.begin(), t.time_s.begin() + std::min(t.time_s.size(), t.path.size()),
              time.begin() + static_cast<ptrdiff_t>(r * points));
    start.insert(start.end(), t.start.data(), t.start.data() + 3);
    length.push_back(static_cast<int64_t>(t.path.size()));
    displacement.push_back(t.displacement_m);
    drift.push_back(t.drift_m);
    circulation.push_back(t.circulation_time_s);
    closure.push_back(t.closure_m);
    end.push_back(EndName(t.end));
  }
  H5Id row = IndexCoordinate(g, "trajectory", k);
  H5Id point = IndexCoordinate(g, "point", points);
  H5Id component = ComponentCoordinate(g);
  const bool ok =
      g.ok() &&
      AttachScales(DoubleArray(g, "path", {k, points, 3}, path.data(), "m"),
                   {row, point, component}) &&
      AttachScales(DoubleArray(g, "time", {k, points}, time.data(), "s"), {row, point}) &&
      AttachScales(DoubleArray(g, "start", {k, 3}, start.data(), "m"), {row, component}) &&
      AttachScales(Int64Array(g, "length", length, "1"), {row}) &&
      Along(g, row, "displacement", displacement, "m") && Along(g, row, "drift", drift, "m") &&
      Along(g, row, "circulation_time", circulation, "s") &&
      Along(g, row, "closure", closure, "m") && AttachScales(StringArray(g, "end", end), {row});
  if (!ok) return Internal("cannot write /trajectories");
  AttrDouble(g, "height_above_wall_m", o.trajectory_height_m);
  AttrInt(g, "count", static_cast<int64_t>(k));
  return Status::Ok();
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
    H5Id x = Coordinate(p, "x", t.x_m, "m");
    if (!p.ok() || !Along(p, x, "surface_z", t.surface_z_m, "m") ||
        !Along(p, x, "lower_z", t.lower_z_m, "m"))
      return Internal("cannot write /topography/" + name);
    AttrDouble(p, "plane_y_m", t.plane_y_m);
  }
  return Status::Ok();
}

}  // namespace dem
