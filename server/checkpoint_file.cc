#include "server/checkpoint_file.h"

#include "server/durable_file.h"
#include "server/failpoint.h"
#include "server/hdf5_attributes.h"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

namespace dem {
namespace {

static_assert(std::is_same_v<hid_t, int64_t>, "hid_t is kept as int64_t in the header");
static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "Vec3 arrays are n x 3 doubles");

constexpr const char* kFormat = "dem.v1.checkpoint";
constexpr int64_t kFormatVersion = 1;

// HDF5's own error printing off: every failure here becomes a Status or an archive error.
void QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

template <class T>
struct H5Type;
template <>
struct H5Type<double> {
  static hid_t Mem() { return H5T_NATIVE_DOUBLE; }
  static hid_t File() { return H5T_IEEE_F64LE; }
};
template <>
struct H5Type<float> {
  static hid_t Mem() { return H5T_NATIVE_FLOAT; }
  static hid_t File() { return H5T_IEEE_F32LE; }
};
template <>
struct H5Type<uint8_t> {
  static hid_t Mem() { return H5T_NATIVE_UINT8; }
  static hid_t File() { return H5T_STD_U8LE; }
};
template <>
struct H5Type<int32_t> {
  static hid_t Mem() { return H5T_NATIVE_INT32; }
  static hid_t File() { return H5T_STD_I32LE; }
};
template <>
struct H5Type<uint32_t> {
  static hid_t Mem() { return H5T_NATIVE_UINT32; }
  static hid_t File() { return H5T_STD_U32LE; }
};
template <>
struct H5Type<int64_t> {
  static hid_t Mem() { return H5T_NATIVE_INT64; }
  static hid_t File() { return H5T_STD_I64LE; }
};
template <>
struct H5Type<uint64_t> {
  static hid_t Mem() { return H5T_NATIVE_UINT64; }
  static hid_t File() { return H5T_STD_U64LE; }
};

// Header strings (the effective spec is the longest) are far below this; a larger size in a
// damaged header must not size an allocation.
constexpr size_t kMaxStringAttr = 1 << 20;

// One element: the attribute reads below hold exactly one value.
bool IsSingleValue(hid_t a) {
  const hid_t space = H5Aget_space(a);
  const bool one = space >= 0 && H5Sget_simple_extent_npoints(space) == 1;
  if (space >= 0) H5Sclose(space);
  return one;
}

bool ReadStringAttr(hid_t obj, const char* name, std::string* out) {
  if (H5Aexists(obj, name) <= 0) return false;
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(a);
  bool ok = H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type) && IsSingleValue(a) &&
            H5Tget_size(type) <= kMaxStringAttr;
  if (ok) {
    std::string s(H5Tget_size(type), '\0');
    ok = H5Aread(a, type, s.data()) >= 0;
    s.resize(std::strlen(s.c_str()));
    *out = s;
  }
  H5Tclose(type);
  H5Aclose(a);
  return ok;
}

bool ReadScalarAttr(hid_t obj, const char* name, hid_t mem, void* out) {
  if (H5Aexists(obj, name) <= 0) return false;
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  const bool ok = a >= 0 && IsSingleValue(a) && H5Aread(a, mem, out) >= 0;
  if (a >= 0) H5Aclose(a);
  return ok;
}

// The saving archive: groups are HDF5 groups, scalars attributes of the current group, arrays
// datasets (Vec3 arrays n x 3). The first HDF5 failure is kept.
class Writer : public Archive {
 public:
  explicit Writer(hid_t root) { groups_.push_back(root); }
  ~Writer() override {
    for (size_t k = 1; k < groups_.size(); ++k) H5Gclose(groups_[k]);
  }
  bool loading() const override { return false; }
  void BeginGroup(const char* name) override {
    const hid_t g = H5Gcreate2(groups_.back(), name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) Fail(std::string("cannot create group ") + name);
    groups_.push_back(g);
  }
  void EndGroup() override {
    if (groups_.back() >= 0) H5Gclose(groups_.back());
    groups_.pop_back();
  }
  void Field(const char* name, double& v) override { Scalar(name, v); }
  void Field(const char* name, int64_t& v) override { Scalar(name, v); }
  void Field(const char* name, std::vector<double>& v) override { Array(name, v, 1); }
  void Field(const char* name, std::vector<float>& v) override { Array(name, v, 1); }
  void Field(const char* name, std::vector<Eigen::Vector3d>& v) override {
    Write(name, H5Type<double>::Mem(), H5Type<double>::File(), v.size(), 3,
          v.empty() ? nullptr : v.front().data());
  }
  void Field(const char* name, std::vector<uint8_t>& v) override { Array(name, v, 1); }
  void Field(const char* name, std::vector<int32_t>& v) override { Array(name, v, 1); }
  void Field(const char* name, std::vector<uint32_t>& v) override { Array(name, v, 1); }
  void Field(const char* name, std::vector<int64_t>& v) override { Array(name, v, 1); }
  void Field(const char* name, std::vector<uint64_t>& v) override { Array(name, v, 1); }
  using Archive::Field;

 private:
  template <class T>
  void Scalar(const char* name, T& v) {
    if (groups_.back() < 0) return;
    WriteScalarAttribute(groups_.back(), name, H5Type<T>::Mem(), H5Type<T>::File(), &v);
  }
  template <class T>
  void Array(const char* name, std::vector<T>& v, size_t per_row) {
    Write(name, H5Type<T>::Mem(), H5Type<T>::File(), v.size(), per_row, v.data());
  }
  void Write(const char* name, hid_t mem, hid_t file, size_t rows, size_t per_row,
             const void* data) {
    if (groups_.back() < 0) return;
    const hsize_t dims[2] = {rows, per_row};
    const hid_t space = H5Screate_simple(per_row > 1 ? 2 : 1, dims, nullptr);
    const hid_t d =
        H5Dcreate2(groups_.back(), name, file, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (d < 0 || (rows > 0 && H5Dwrite(d, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0))
      Fail(std::string("cannot write dataset ") + name);
    if (d >= 0) H5Dclose(d);
    H5Sclose(space);
  }
  std::vector<hid_t> groups_;
};

std::string Errno(const std::string& what, const std::string& path) {
  return what + " " + path + ": " + std::strerror(errno);
}

Status WriteHeader(hid_t file, const CheckpointHeader& h) {
  const hid_t g = H5Gcreate2(file, "checkpoint", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return Internal("cannot create /checkpoint");
  WriteStringAttribute(g, "format", kFormat);
  WriteInt64Attribute(g, "format_version", kFormatVersion);
  WriteInt64Attribute(g, "step", h.step);
  WriteInt64Attribute(g, "phase", h.phase);
  WriteScalarAttribute(g, "time_s", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE, &h.time_s);
  WriteStringAttribute(g, "written_utc", h.written_utc);
  WriteStringAttribute(g, "bed_key", h.bed_key);
  H5Gclose(g);
  if (!WriteProvenance(file, h.provenance, ProvenanceStrings::kFixedSize))
    return Internal("cannot create /provenance");
  return Status::Ok();
}

// The HDF5 part: header, /state, and `complete` last, then closed.
Status WriteFile(const std::string& tmp, const CheckpointHeader& header, RunState& state) {
  const hid_t file = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) return Internal(Errno("cannot create", tmp));
  Status s = WriteHeader(file, header);
  Failpoint("checkpoint-write");  // the file half written
  if (s.ok()) {
    const hid_t root = H5Gcreate2(file, "state", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    Writer writer(root);
    state.Visit(writer);  // a saving archive only reads the fields
    if (!writer.ok()) s = Internal("checkpoint " + tmp + ": " + writer.error());
    if (root >= 0) H5Gclose(root);
  }
  if (s.ok()) {
    const int64_t complete = 1;
    WriteScalarAttribute(file, "complete", H5T_NATIVE_INT64, H5T_STD_I64LE, &complete);
  }
  if (H5Fclose(file) < 0 && s.ok()) s = Internal(Errno("cannot close", tmp));
  return s;
}

}  // namespace

Status WriteCheckpoint(const std::string& path, const CheckpointHeader& header, RunState& state) {
  QuietHdf5();
  const std::string tmp = path + ".tmp";
  const std::string dir = std::filesystem::path(path).parent_path().string();
  Status s = WriteFile(tmp, header, state);
  if (s.ok() && !FsyncPath(tmp, false)) s = Internal(Errno("cannot fsync", tmp));
  if (s.ok() && std::rename(tmp.c_str(), path.c_str()) != 0)
    s = Internal(Errno("cannot rename " + tmp + " to", path));
  if (s.ok() && !FsyncPath(dir.empty() ? "." : dir, true))
    s = Internal(Errno("cannot fsync directory", dir));
  if (!s.ok()) ::unlink(tmp.c_str());
  return s;
}

StatusOr<std::unique_ptr<CheckpointReader>> CheckpointReader::Open(const std::string& path) {
  QuietHdf5();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound("no checkpoint " + path);
  std::unique_ptr<CheckpointReader> r(new CheckpointReader());
  r->file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (r->file_ < 0) return InvalidArgument(path + " is not an HDF5 file (truncated or damaged)");
  int64_t complete = 0, version = 0;
  std::string format;
  CheckpointHeader& h = r->header_;
  const hid_t g = H5Gopen2(r->file_, "checkpoint", H5P_DEFAULT);
  const hid_t p = H5Gopen2(r->file_, "provenance", H5P_DEFAULT);
  const bool header_ok = g >= 0 && p >= 0 && ReadStringAttr(g, "format", &format) &&
                         format == kFormat &&
                         ReadScalarAttr(g, "format_version", H5T_NATIVE_INT64, &version) &&
                         ReadScalarAttr(g, "step", H5T_NATIVE_INT64, &h.step) &&
                         ReadScalarAttr(g, "phase", H5T_NATIVE_INT64, &h.phase) &&
                         ReadScalarAttr(g, "time_s", H5T_NATIVE_DOUBLE, &h.time_s) &&
                         ReadStringAttr(g, "written_utc", &h.written_utc) &&
                         ReadStringAttr(g, "bed_key", &h.bed_key) &&
                         ReadStringAttr(p, "job_id", &h.provenance.job_id) &&
                         ReadStringAttr(p, "spec_json", &h.provenance.spec_json) &&
                         ReadStringAttr(p, "spec_sha256", &h.provenance.spec_sha256) &&
                         ReadScalarAttr(p, "threads", H5T_NATIVE_INT64, &h.provenance.threads) &&
                         ReadScalarAttr(p, "resumes", H5T_NATIVE_INT64, &h.provenance.resumes);
  if (g >= 0) H5Gclose(g);
  if (p >= 0) H5Gclose(p);
  if (!header_ok) return InvalidArgument(path + ": no valid /checkpoint header (not a checkpoint)");
  // Counts the resume adds to (resumes + 1) and reports: negative or at the type's end, a damaged
  // header.
  if (h.provenance.resumes < 0 || h.provenance.resumes == std::numeric_limits<int64_t>::max() ||
      h.step < 0)
    return InvalidArgument(path + ": /checkpoint header out of range (resumes " +
                           std::to_string(h.provenance.resumes) + ", step " +
                           std::to_string(h.step) + ")");
  if (version != kFormatVersion)
    return InvalidArgument(path + ": checkpoint format version " + std::to_string(version) +
                           ", this demd reads " + std::to_string(kFormatVersion));
  if (!ReadScalarAttr(r->file_, "complete", H5T_NATIVE_INT64, &complete) || complete != 1)
    return InvalidArgument(path + ": checkpoint incomplete (no complete = 1)");
  const hid_t root = H5Gopen2(r->file_, "state", H5P_DEFAULT);
  if (root < 0) return InvalidArgument(path + ": no /state");
  r->groups_.push_back(root);
  r->path_ = "/state";
  return r;
}

CheckpointReader::~CheckpointReader() {
  for (hid_t g : groups_)
    if (g >= 0) H5Gclose(g);
  if (file_ >= 0) H5Fclose(file_);
}

void CheckpointReader::BeginGroup(const char* name) {
  const hid_t parent = groups_.back();
  const hid_t g = parent >= 0 && H5Lexists(parent, name, H5P_DEFAULT) > 0
                      ? H5Gopen2(parent, name, H5P_DEFAULT)
                      : -1;
  if (g < 0) Fail("missing group " + path_ + "/" + name);
  groups_.push_back(g);
  path_ += std::string("/") + name;
}

void CheckpointReader::EndGroup() {
  if (groups_.back() >= 0) H5Gclose(groups_.back());
  groups_.pop_back();
  path_.resize(path_.rfind('/'));
}

void CheckpointReader::Field(const char* name, double& value) {
  if (groups_.back() < 0 || !ok()) return;
  if (!ReadScalarAttr(groups_.back(), name, H5T_NATIVE_DOUBLE, &value))
    Fail("missing " + path_ + "/" + name);
}

void CheckpointReader::Field(const char* name, int64_t& value) {
  if (groups_.back() < 0 || !ok()) return;
  if (!ReadScalarAttr(groups_.back(), name, H5T_NATIVE_INT64, &value))
    Fail("missing " + path_ + "/" + name);
}

template <class T>
void CheckpointReader::ReadVector(const char* name, int64_t mem_type, size_t per_row,
                                  std::vector<T>& values) {
  if (groups_.back() < 0 || !ok()) return;
  const std::string where = path_ + "/" + name;
  if (H5Lexists(groups_.back(), name, H5P_DEFAULT) <= 0) return Fail("missing " + where);
  const hid_t d = H5Dopen2(groups_.back(), name, H5P_DEFAULT);
  const hid_t space = H5Dget_space(d);
  const hid_t type = H5Dget_type(d);
  // The rank before the dims: HDF5 writes all of them, and there is room for two (a rank-3 dataset
  // wrote past `dims`, unseen by ASan, which does not see inside HDF5).
  const int rank = H5Sget_simple_extent_ndims(space);
  hsize_t dims[2] = {0, 0};
  const bool shape_ok = (per_row > 1 ? rank == 2 : rank == 1) &&
                        H5Sget_simple_extent_dims(space, dims, nullptr) == rank &&
                        (per_row == 1 || dims[1] == per_row);
  // The rows as stored: every element written (never compressed, never left to fill values), and
  // no more of them than the file's bytes hold, so that a damaged shape cannot size the allocation
  // below.
  const size_t element = type >= 0 ? H5Tget_size(type) : 0;
  hsize_t file_size = 0;
  H5Fget_filesize(file_, &file_size);
  const bool stored = element > 0 && dims[0] <= file_size / (per_row * element) &&
                      H5Dget_storage_size(d) >= dims[0] * per_row * element;
  if (!shape_ok) {
    Fail(where + " has the wrong shape");
  } else if (!stored) {
    Fail(where + ": " + std::to_string(dims[0]) + " rows, more than the file stores");
  } else {
    values.resize(dims[0]);  // one element per row (a Vec3 is a row of 3)
    if (dims[0] > 0 && H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
      Fail("cannot read " + where);
  }
  if (type >= 0) H5Tclose(type);
  H5Sclose(space);
  H5Dclose(d);
}

void CheckpointReader::Field(const char* name, std::vector<double>& v) {
  ReadVector<double>(name, H5T_NATIVE_DOUBLE, 1, v);
}
void CheckpointReader::Field(const char* name, std::vector<float>& v) {
  ReadVector<float>(name, H5T_NATIVE_FLOAT, 1, v);
}
void CheckpointReader::Field(const char* name, std::vector<Eigen::Vector3d>& v) {
  ReadVector<Eigen::Vector3d>(name, H5T_NATIVE_DOUBLE, 3, v);
}
void CheckpointReader::Field(const char* name, std::vector<uint8_t>& v) {
  ReadVector<uint8_t>(name, H5T_NATIVE_UINT8, 1, v);
}
void CheckpointReader::Field(const char* name, std::vector<int32_t>& v) {
  ReadVector<int32_t>(name, H5T_NATIVE_INT32, 1, v);
}
void CheckpointReader::Field(const char* name, std::vector<uint32_t>& v) {
  ReadVector<uint32_t>(name, H5T_NATIVE_UINT32, 1, v);
}
void CheckpointReader::Field(const char* name, std::vector<int64_t>& v) {
  ReadVector<int64_t>(name, H5T_NATIVE_INT64, 1, v);
}
void CheckpointReader::Field(const char* name, std::vector<uint64_t>& v) {
  ReadVector<uint64_t>(name, H5T_NATIVE_UINT64, 1, v);
}

}  // namespace dem
