// dem_fields_observables: the bulk observables of /summary (angle of repose, flowing layer at the
// centre, surface speed), recomputed by core/analysis from the /fields group of an HDF5 file. The
// file is either a demd result or one whose /fields were filled from another program's particles
// on the same grid (bench/observables.py --write-fields), so that both programs' fields go through
// the very definition /summary reports (bench/surface_speed_seeds.sh).
//
//   dem_fields_observables FILE.h5   prints one JSON line
//
// Reads /fields/{compacity,velocity,samples,valid} with their "origin" and "spacing" attributes,
// and the tumbler radius from /spec's "tumbler_diameter" attribute.
#include <hdf5.h>

#include <cstdio>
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

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s FILE.h5\n", argv[0]);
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
      "%.6g, \"surface_columns\": %d, \"flowing_layer_thickness_m\": %.6g}\n",
      b.angle.angle_deg, b.surface_speed.speed_m_s, b.surface_speed.streamwise_m_s,
      b.surface_speed.columns, b.flowing_layer.centre_thickness_m);
  return 0;
}
