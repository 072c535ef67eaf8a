// The writing side of the result file (docs/hdf5_layout.md): HDF5 identifiers that close
// themselves, attributes, datasets with their units, variable-length UTF-8 strings, and the
// coordinates that are HDF5 dimension scales, so that netCDF readers (xarray with h5netcdf) name
// every axis instead of inventing phony dimensions.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

namespace dem {

// RAII for HDF5 identifiers; each kind has its own close function.
class H5Id {
 public:
  H5Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Id() {
    if (id_ >= 0) close_(id_);
  }
  H5Id(H5Id&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  H5Id& operator=(H5Id&&) = delete;
  operator hid_t() const { return id_; }  // NOLINT: used as the C handle
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

H5Id Group(hid_t parent, const std::string& name);

void AttrDouble(hid_t obj, const char* name, double v);
void AttrInt(hid_t obj, const char* name, int64_t v);
void AttrUInt(hid_t obj, const char* name, uint64_t v);
// Variable-length UTF-8: h5py reads str, not bytes.
void AttrString(hid_t obj, const char* name, const std::string& v);
// 1-D doubles; an empty list gets a null dataspace (h5py reads it as Empty).
void AttrVector(hid_t obj, const char* name, const double* v, hsize_t n);

// A dataset of `dims` from `data` (row-major, memory type `mem`, stored as `file`); chunked and
// deflated from 4096 values on. Zero-length dimensions are allowed.
H5Id WriteDataset(hid_t parent, const char* name, hid_t mem, hid_t file,
                  const std::vector<hsize_t>& dims, const void* data);
// Doubles with their `units` ("m", "m/s", "1", ...; docs/hdf5_layout.md "Units").
H5Id DoubleArray(hid_t parent, const char* name, const std::vector<hsize_t>& dims,
                 const double* data, const char* units);
H5Id Int64Array(hid_t parent, const char* name, const std::vector<int64_t>& values,
                const char* units);
// Variable-length UTF-8 strings, 1-D.
H5Id StringArray(hid_t parent, const char* name, const std::vector<std::string>& values);

// Coordinates: 1-D datasets made dimension scales named after themselves (the dimension's name in
// xarray), with units.
H5Id Coordinate(hid_t parent, const char* name, const std::vector<double>& values,
                const char* units);
H5Id Int64Coordinate(hid_t parent, const char* name, const std::vector<int64_t>& values,
                     const char* units);
// 0, 1, ..., n - 1, units "1": an axis whose only coordinate is the index.
H5Id IndexCoordinate(hid_t parent, const char* name, hsize_t n);
// "x", "y", "z": the labels of a 3-vector's axis (strings, so no units).
H5Id ComponentCoordinate(hid_t parent);
// Attaches scales[i] to dimension i of `ds`; false if `ds` or a scale is invalid or one fails.
bool AttachScales(hid_t ds, std::initializer_list<hid_t> scales);

}  // namespace dem
