// Shared helpers of the service tests: tiny real jobs, scratch directories, HDF5 readers.
#pragma once

#include <gtest/gtest.h>
#include <hdf5.h>
#include <hdf5_hl.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "dem/v1/dem.pb.h"
#include "server/job_queue.h"

namespace dem::testing {

// A real job that finishes in a second or two: ~160 particles of 8 mm, 60 rpm, a short window.
inline v1::JobSpec TinySpec(double sample_revolutions = 0.02) {
  v1::JobSpec s;
  s.set_fill(0.05);
  s.set_roughness(0.0);
  s.set_rpm(60);
  s.set_d(0.008);
  s.set_settle_time(0.05);
  s.set_warmup_revolutions(0.0);
  s.set_sample_revolutions(sample_revolutions);
  s.set_threads(1);
  s.set_name("tiny");
  return s;
}

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("dem-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A job queue on `dir` with `workers` workers, not started.
inline std::unique_ptr<JobQueue> OpenQueue(const TempDir& dir, int workers = 1) {
  JobQueueOptions o;
  o.data_dir = dir.path().string();
  o.workers = workers;
  auto q = JobQueue::Open(o);
  EXPECT_TRUE(q.ok()) << q.status().message();
  return q.ok() ? std::move(*q) : nullptr;
}

// Polls `pred` every 20 ms until it holds or `timeout` passes.
template <class Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

inline double ReadDoubleAttr(hid_t file, const char* object, const char* name) {
  double v = std::numeric_limits<double>::quiet_NaN();
  hid_t a = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return v;
  H5Aread(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
  return v;
}

inline int64_t ReadIntAttr(hid_t file, const char* object, const char* name) {
  int64_t v = -1;
  hid_t a = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return v;
  H5Aread(a, H5T_NATIVE_INT64, &v);
  H5Aclose(a);
  return v;
}

// Dimensions of a dataset (empty if absent).
inline std::vector<hsize_t> DatasetDims(hid_t file, const char* path) {
  std::vector<hsize_t> dims;
  if (H5Lexists(file, path, H5P_DEFAULT) <= 0) return dims;
  hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  hid_t s = H5Dget_space(d);
  dims.resize(H5Sget_simple_extent_ndims(s));
  H5Sget_simple_extent_dims(s, dims.data(), nullptr);
  H5Sclose(s);
  H5Dclose(d);
  return dims;
}

inline std::vector<double> ReadDoubles(hid_t file, const char* path) {
  std::vector<hsize_t> dims = DatasetDims(file, path);
  size_t n = 1;
  for (hsize_t d : dims) n *= d;
  std::vector<double> out(dims.empty() ? 0 : n);
  if (out.empty()) return out;
  hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
  H5Dclose(d);
  return out;
}

// A 1-D double attribute (empty if absent).
inline std::vector<double> ReadDoubleVectorAttr(hid_t file, const char* object, const char* name) {
  std::vector<double> v;
  hid_t a = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return v;
  hid_t s = H5Aget_space(a);
  const hssize_t n = H5Sget_simple_extent_npoints(s);
  v.resize(n > 0 ? static_cast<size_t>(n) : 0);
  if (!v.empty()) H5Aread(a, H5T_NATIVE_DOUBLE, v.data());
  H5Sclose(s);
  H5Aclose(a);
  return v;
}

// A string attribute, fixed-length (checkpoints) or variable-length (results); "" if absent.
inline std::string ReadStringAttr(hid_t file, const char* object, const char* name) {
  hid_t a = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return "";
  hid_t t = H5Aget_type(a);
  std::string v;
  if (H5Tis_variable_str(t) > 0) {
    char* text = nullptr;
    if (H5Aread(a, t, &text) >= 0 && text != nullptr) v = text;
    H5free_memory(text);
  } else {
    v.assign(H5Tget_size(t), '\0');
    H5Aread(a, t, v.data());
    v = v.substr(0, v.find('\0'));
  }
  H5Tclose(t);
  H5Aclose(a);
  return v;
}

// Whether a string attribute is variable-length UTF-8 (how results store every string).
inline bool IsUtf8StringAttr(hid_t file, const char* object, const char* name) {
  hid_t a = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return false;
  hid_t t = H5Aget_type(a);
  const bool utf8 =
      H5Tget_class(t) == H5T_STRING && H5Tis_variable_str(t) > 0 && H5Tget_cset(t) == H5T_CSET_UTF8;
  H5Tclose(t);
  H5Aclose(a);
  return utf8;
}

// A 1-D dataset of variable-length strings (empty if absent).
inline std::vector<std::string> ReadStrings(hid_t file, const char* path) {
  std::vector<std::string> out;
  const std::vector<hsize_t> dims = DatasetDims(file, path);
  if (dims.size() != 1) return out;
  hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  hid_t t = H5Dget_type(d);
  std::vector<char*> text(dims[0], nullptr);
  if (H5Tis_variable_str(t) > 0 && !text.empty() &&
      H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data()) >= 0) {
    for (char* s : text) {
      out.push_back(s != nullptr ? s : "");
      H5free_memory(s);
    }
  }
  H5Tclose(t);
  H5Dclose(d);
  return out;
}

// The path of the dimension scale attached to each dimension of a dataset ("" where none): the
// names xarray gives the axes.
inline std::vector<std::string> DimensionScales(hid_t file, const char* path) {
  const std::vector<hsize_t> dims = DatasetDims(file, path);
  std::vector<std::string> names(dims.size());
  if (dims.empty()) return names;
  hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  for (unsigned i = 0; i < dims.size(); ++i) {
    H5DSiterate_scales(
        d, i, nullptr,
        [](hid_t, unsigned, hid_t scale, void* out) -> herr_t {
          char name[256] = {};
          H5Iget_name(scale, name, sizeof name);
          *static_cast<std::string*>(out) = name;
          return 1;  // the first scale only
        },
        &names[i]);
  }
  H5Dclose(d);
  return names;
}

}  // namespace dem::testing
