// dem_fields_observables: the bulk observables of /summary (angle of repose, flowing layer at the
// centre, surface speed), recomputed by core/analysis from the /fields group of an HDF5 file. The
// file is either a demd result or one whose /fields were filled from another program's particles
// on the same grid (bench/observables.py --write-fields), so that both programs' fields go through
// the very definition /summary reports (bench/surface_speed_seeds.sh).
//
//   dem_fields_observables FILE.h5                     prints one JSON line
//   dem_fields_observables FILE.h5 --depth X0 H1,H2,...  adds the mean trajectories from the seed
//   at
//       axial position X0 (m) at each height H above the wall (m), through core/analysis's own
//       integrator: the paper's figure depth30 (seeds 2, 6, 10, 14 and 18 mm above the wall)
//
// Reads /fields/{compacity,velocity,samples,valid} with their "origin" and "spacing" attributes,
// and the tumbler radius from /spec's "tumbler_diameter" attribute.
#include <hdf5.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "core/analysis/observables.h"
#include "server/hdf5_writer.h"  // H5Id

namespace {

using dem::H5Id;

// Reads a double attribute of exactly `n` elements.
bool ReadAttr(hid_t obj, const char* name, double* out, size_t n) {
  H5Id a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (a < 0) return false;
  H5Id space(H5Aget_space(a), H5Sclose);
  return space >= 0 && static_cast<size_t>(H5Sget_simple_extent_npoints(space)) == n &&
         H5Aread(a, H5T_NATIVE_DOUBLE, out) >= 0;
}

// Reads a dataset of `count` elements into `out` (resized), as `memtype`.
template <class T>
bool ReadDataset(hid_t group, const char* name, hid_t memtype, size_t count, std::vector<T>* out) {
  H5Id d(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);
  if (d < 0) return false;
  H5Id space(H5Dget_space(d), H5Sclose);
  if (space < 0 || static_cast<size_t>(H5Sget_simple_extent_npoints(space)) != count) return false;
  out->resize(count);
  return H5Dread(d, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) >= 0;
}

bool ReadFields(const char* path, dem::MeanFields* f, double* radius) {
  H5Id file(H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (file < 0) return false;
  H5Id spec(H5Gopen2(file, "spec", H5P_DEFAULT), H5Gclose);
  double diameter = 0.0;
  if (spec < 0 || !ReadAttr(spec, "tumbler_diameter", &diameter, 1)) return false;
  *radius = diameter / 2;
  H5Id g(H5Gopen2(file, "fields", H5P_DEFAULT), H5Gclose);
  if (g < 0 || !ReadAttr(g, "origin", f->origin, 3) || !ReadAttr(g, "spacing", &f->spacing, 1))
    return false;
  H5Id d(H5Dopen2(g, "compacity", H5P_DEFAULT), H5Dclose);
  H5Id space(d >= 0 ? H5Dget_space(d) : -1, H5Sclose);
  hsize_t dims[3];
  if (space < 0 || H5Sget_simple_extent_ndims(space) != 3 ||
      H5Sget_simple_extent_dims(space, dims, nullptr) != 3)
    return false;
  f->nz = static_cast<int>(dims[0]);
  f->ny = static_cast<int>(dims[1]);
  f->nx = static_cast<int>(dims[2]);
  const size_t cells = dims[0] * dims[1] * dims[2];
  return ReadDataset(g, "compacity", H5T_NATIVE_DOUBLE, cells, &f->compacity) &&
         ReadDataset(g, "velocity", H5T_NATIVE_DOUBLE, 3 * cells, &f->velocity) &&
         ReadDataset(g, "samples", H5T_NATIVE_INT64, cells, &f->samples) &&
         ReadDataset(g, "valid", H5T_NATIVE_UINT8, cells, &f->valid);
}

// "0.002,0.006" -> {0.002, 0.006}; false on anything that is not a number.
bool ParseList(const std::string& text, std::vector<double>* out) {
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    out->push_back(std::strtod(item.c_str(), &end));
    if (end == item.c_str() || *end != '\0') return false;
  }
  return !out->empty();
}

// The JSON array of one trajectory per height from the seed at x0 (NaN printed as null).
std::string DepthTrajectories(const dem::MeanFields& fields, double radius, double x0,
                              const std::vector<double>& heights) {
  auto number = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return v == v ? std::string(buf) : std::string("null");
  };
  std::string out = "[";
  for (size_t i = 0; i < heights.size(); ++i) {
    const std::vector<Eigen::Vector3d> seed = dem::TrajectorySeeds({x0}, radius, heights[i]);
    dem::Trajectory t;
    if (!seed.empty()) t = dem::IntegrateTrajectory(fields, seed[0]);
    out += (i ? ", " : "") + std::string("{\"height_m\": ") + number(heights[i]) +
           ", \"displacement_m\": " + number(t.displacement_m) +
           ", \"drift_m\": " + number(t.drift_m) +
           ", \"circulation_time_s\": " + number(t.circulation_time_s) + "}";
  }
  return out + "]";
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<double> heights;
  double x0 = 0.0;
  char* end = nullptr;
  const bool depth = argc == 5 && std::string(argv[2]) == "--depth" &&
                     (x0 = std::strtod(argv[3], &end), end != argv[3] && *end == '\0') &&
                     ParseList(argv[4], &heights);
  if (argc != 2 && !depth) {
    std::fprintf(stderr, "usage: %s FILE.h5 [--depth X0 H1,H2,...]\n", argv[0]);
    return 2;
  }
  dem::MeanFields fields;
  double radius = 0.0;
  if (!ReadFields(argv[1], &fields, &radius)) {
    std::fprintf(stderr, "%s: cannot read /fields and /spec tumbler_diameter\n", argv[1]);
    return 1;
  }
  const dem::BulkObservables b = dem::ComputeBulkObservables(fields, radius);
  std::printf(
      "{\"angle_of_repose_deg\": %.6g, \"surface_speed_m_s\": %.6g, \"surface_streamwise_m_s\": "
      "%.6g, \"surface_columns\": %d, \"flowing_layer_thickness_m\": %.6g%s%s}\n",
      b.angle.angle_deg, b.surface_speed.speed_m_s, b.surface_speed.streamwise_m_s,
      b.surface_speed.columns, b.flowing_layer.centre_thickness_m,
      depth ? ", \"depth_trajectories\": " : "",
      depth ? DepthTrajectories(fields, radius, x0, heights).c_str() : "");
  return 0;
}
