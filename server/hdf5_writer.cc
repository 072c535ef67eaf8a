#include "server/hdf5_writer.h"

#include <hdf5_hl.h>

#include <algorithm>

#include "server/hdf5_attributes.h"

namespace dem {
namespace {

H5Id Utf8Type() {
  H5Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  return type;
}

template <class T>
void Scalar(hid_t obj, const char* name, hid_t mem, T v) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id a(H5Acreate2(obj, name, mem, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(a, mem, &v);
}

// Chunks of about 64 Ki values: the leading dimensions shrink first, so a chunk holds whole rows
// (a 3-vector, a trajectory's points) as far as they fit.
std::vector<hsize_t> ChunkDims(const std::vector<hsize_t>& dims, hsize_t total) {
  std::vector<hsize_t> chunk(dims.size());
  hsize_t rest = total, budget = 65536;
  for (size_t i = 0; i < dims.size(); ++i) {
    rest /= dims[i];
    chunk[i] = std::clamp<hsize_t>(budget / std::max<hsize_t>(rest, 1), 1, dims[i]);
    budget = std::max<hsize_t>(1, budget / chunk[i]);
  }
  return chunk;
}

H5Id MakeScale(H5Id ds, const char* name) {
  if (ds.ok() && H5DSset_scale(ds, name) < 0) return H5Id(-1, H5Dclose);
  return ds;
}

}  // namespace

H5Id Group(hid_t parent, const std::string& name) {
  return H5Id(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
}

void AttrDouble(hid_t obj, const char* name, double v) { Scalar(obj, name, H5T_NATIVE_DOUBLE, v); }
void AttrInt(hid_t obj, const char* name, int64_t v) { Scalar(obj, name, H5T_NATIVE_INT64, v); }
void AttrUInt(hid_t obj, const char* name, uint64_t v) { Scalar(obj, name, H5T_NATIVE_UINT64, v); }
void AttrString(hid_t obj, const char* name, const std::string& v) {
  WriteUtf8Attribute(obj, name, v);
}
void AttrVector(hid_t obj, const char* name, const double* v, hsize_t n) {
  H5Id space(n > 0 ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_NULL), H5Sclose);
  H5Id a(H5Acreate2(obj, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (n > 0) H5Awrite(a, H5T_NATIVE_DOUBLE, v);
}

H5Id WriteDataset(hid_t parent, const char* name, hid_t mem, hid_t file,
                  const std::vector<hsize_t>& dims, const void* data) {
  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total >= 4096) {  // fields and particles compress well; small arrays stay contiguous
    const std::vector<hsize_t> chunk = ChunkDims(dims, total);
    H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(dcpl, 4);
  }
  H5Id ds(H5Dcreate2(parent, name, file, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose);
  if (ds.ok() && total > 0 && H5Dwrite(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    return H5Id(-1, H5Dclose);
  return ds;
}

H5Id DoubleArray(hid_t parent, const char* name, const std::vector<hsize_t>& dims,
                 const double* data, const char* units) {
  H5Id ds = WriteDataset(parent, name, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, dims, data);
  if (ds.ok()) AttrString(ds, "units", units);
  return ds;
}

H5Id Int64Array(hid_t parent, const char* name, const std::vector<int64_t>& values,
                const char* units) {
  H5Id ds =
      WriteDataset(parent, name, H5T_NATIVE_INT64, H5T_STD_I64LE, {values.size()}, values.data());
  if (ds.ok()) AttrString(ds, "units", units);
  return ds;
}

H5Id StringArray(hid_t parent, const char* name, const std::vector<std::string>& values) {
  std::vector<const char*> text;
  for (const std::string& v : values) text.push_back(v.c_str());
  H5Id type = Utf8Type();
  const hsize_t n = values.size();
  H5Id space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  H5Id ds(H5Dcreate2(parent, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (ds.ok() && n > 0 && H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data()) < 0)
    return H5Id(-1, H5Dclose);
  return ds;
}

H5Id Coordinate(hid_t parent, const char* name, const std::vector<double>& values,
                const char* units) {
  return MakeScale(DoubleArray(parent, name, {values.size()}, values.data(), units), name);
}

H5Id Int64Coordinate(hid_t parent, const char* name, const std::vector<int64_t>& values,
                     const char* units) {
  return MakeScale(Int64Array(parent, name, values, units), name);
}

H5Id IndexCoordinate(hid_t parent, const char* name, hsize_t n) {
  std::vector<int64_t> index(n);
  for (hsize_t i = 0; i < n; ++i) index[i] = static_cast<int64_t>(i);
  return Int64Coordinate(parent, name, index, "1");
}

H5Id ComponentCoordinate(hid_t parent) {
  return MakeScale(StringArray(parent, "component", {"x", "y", "z"}), "component");
}

bool AttachScales(hid_t ds, std::initializer_list<hid_t> scales) {
  if (ds < 0) return false;
  unsigned dim = 0;
  for (hid_t scale : scales)
    if (scale < 0 || H5DSattach_scale(ds, scale, dim++) < 0) return false;
  return true;
}

}  // namespace dem
