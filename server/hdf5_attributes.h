// Scalar attributes of HDF5 objects, for the files' headers (/checkpoint, /provenance): strings,
// fixed-size (checkpoints, whose hardened reader takes only those) or variable-length UTF-8
// (results: h5py reads them as str), and little-endian int64 and double values. Failures are left
// to the caller's check of the file (a header read back misses the attribute).
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>

namespace dem {

inline void WriteStringAttribute(hid_t obj, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, type, value.c_str());
    H5Aclose(a);
  }
  H5Sclose(space);
  H5Tclose(type);
}

inline void WriteUtf8Attribute(hid_t obj, const char* name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    const char* text = value.c_str();
    H5Awrite(a, type, &text);
    H5Aclose(a);
  }
  H5Sclose(space);
  H5Tclose(type);
}

// A scalar of memory type `mem` stored as `file`.
inline void WriteScalarAttribute(hid_t obj, const char* name, hid_t mem, hid_t file,
                                 const void* value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, file, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, mem, value);
    H5Aclose(a);
  }
  H5Sclose(space);
}

inline void WriteInt64Attribute(hid_t obj, const char* name, int64_t value) {
  WriteScalarAttribute(obj, name, H5T_NATIVE_INT64, H5T_STD_I64LE, &value);
}

}  // namespace dem
