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

namespace {

// Closes an HDF5 handle on scope exit.
struct Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Handle() {
    if (id >= 0) close(id);
  }
};

// Reads a double attribute of exactly `n` elements.
bool ReadAttr(hid_t obj, const char* name, double* out, size_t n) {
  Handle a{H5Aopen(obj, name, H5P_DEFAULT), H5Aclose};
  if (a.id < 0) return false;
  Handle space{H5Aget_space(a.id), H5Sclose};
  return space.id >= 0 && static_cast<size_t>(H5Sget_simple_extent_npoints(space.id)) == n &&
         H5Aread(a.id, H5T_NATIVE_DOUBLE, out) >= 0;
}

// Reads a dataset of `count` elements into `out` (resized), as `memtype`.
template <class T>
bool ReadDataset(hid_t group, const char* name, hid_t memtype, size_t count, std::vector<T>* out) {
  Handle d{H5Dopen2(group, name, H5P_DEFAULT), H5Dclose};
  if (d.id < 0) return false;
  Handle space{H5Dget_space(d.id), H5Sclose};
  if (space.id < 0 || static_cast<size_t>(H5Sget_simple_extent_npoints(space.id)) != count)
    return false;
  out->resize(count);
  return H5Dread(d.id, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) >= 0;
}

bool ReadFields(const char* path, dem::MeanFields* f, double* radius) {
  Handle file{H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
  if (file.id < 0) return false;
  Handle spec{H5Gopen2(file.id, "spec", H5P_DEFAULT), H5Gclose};
  double diameter = 0.0;
  if (spec.id < 0 || !ReadAttr(spec.id, "tumbler_diameter", &diameter, 1)) return false;
  *radius = diameter / 2;
  Handle g{H5Gopen2(file.id, "fields", H5P_DEFAULT), H5Gclose};
  if (g.id < 0 || !ReadAttr(g.id, "origin", f->origin, 3) ||
      !ReadAttr(g.id, "spacing", &f->spacing, 1))
    return false;
  Handle d{H5Dopen2(g.id, "compacity", H5P_DEFAULT), H5Dclose};
  Handle space{d.id >= 0 ? H5Dget_space(d.id) : -1, H5Sclose};
  hsize_t dims[3];
  if (space.id < 0 || H5Sget_simple_extent_ndims(space.id) != 3 ||
      H5Sget_simple_extent_dims(space.id, dims, nullptr) != 3)
    return false;
  f->nz = static_cast<int>(dims[0]);
  f->ny = static_cast<int>(dims[1]);
  f->nx = static_cast<int>(dims[2]);
  const size_t cells = dims[0] * dims[1] * dims[2];
  return ReadDataset(g.id, "compacity", H5T_NATIVE_DOUBLE, cells, &f->compacity) &&
         ReadDataset(g.id, "velocity", H5T_NATIVE_DOUBLE, 3 * cells, &f->velocity) &&
         ReadDataset(g.id, "samples", H5T_NATIVE_INT64, cells, &f->samples) &&
         ReadDataset(g.id, "valid", H5T_NATIVE_UINT8, cells, &f->valid);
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
