// Saving and restoring state by named fields, without core/ knowing the file format. A class lists
// its fields once, in `void Visit(Archive& ar)`, and the same function saves (the archive reads
// each field) and restores (the archive overwrites each field): the checkpoint writer and reader
// cannot drift apart. Groups nest, like directories. The server implements the archive over HDF5
// (server/checkpoint_file.h); docs/checkpoints.md lists the fields.
//
// Restoring: an archive that misses a field or finds the wrong type records the first error and
// leaves the field as it was; Visit functions also report inconsistent sizes with Fail(). The
// caller checks status() and discards a half-restored object.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace dem {

class Archive {
 public:
  virtual ~Archive() = default;

  // True when the archive restores (fields are overwritten), false when it saves.
  virtual bool loading() const = 0;

  virtual void BeginGroup(const char* name) = 0;
  virtual void EndGroup() = 0;

  virtual void Field(const char* name, double& value) = 0;
  virtual void Field(const char* name, int64_t& value) = 0;
  virtual void Field(const char* name, std::vector<double>& values) = 0;
  virtual void Field(const char* name, std::vector<float>& values) = 0;
  virtual void Field(const char* name, std::vector<Eigen::Vector3d>& values) = 0;
  virtual void Field(const char* name, std::vector<uint8_t>& values) = 0;
  virtual void Field(const char* name, std::vector<int32_t>& values) = 0;
  virtual void Field(const char* name, std::vector<uint32_t>& values) = 0;
  virtual void Field(const char* name, std::vector<int64_t>& values) = 0;
  virtual void Field(const char* name, std::vector<uint64_t>& values) = 0;

  // Narrower scalars, stored as int64.
  void Field(const char* name, int& value) {
    int64_t v = value;
    Field(name, v);
    value = static_cast<int>(v);
  }
  void Field(const char* name, bool& value) {
    int64_t v = value ? 1 : 0;
    Field(name, v);
    value = v != 0;
  }
  void Field(const char* name, uint64_t& value) {
    int64_t v = static_cast<int64_t>(value);
    Field(name, v);
    value = static_cast<uint64_t>(v);
  }

  // A restored count that the run goes on incrementing (steps, observations, entries): refused
  // outside [0, kMaxCount] (64-bit) or [0, kMaxCount32] (32-bit), so that a damaged checkpoint
  // cannot make an increment overflow. Both leave more room than any accepted job uses.
  static constexpr int64_t kMaxCount = int64_t{1} << 53;
  static constexpr int32_t kMaxCount32 = int32_t{1} << 30;
  void CheckCount(const char* name, int64_t value) {
    if (loading() && !(value >= 0 && value <= kMaxCount))
      Fail(std::string(name) + " = " + std::to_string(value) + " out of range [0, 2^53]");
  }
  template <class T>
  void CheckCounts(const char* name, const std::vector<T>& values) {
    if (!loading()) return;
    constexpr int64_t limit = sizeof(T) < sizeof(int64_t) ? kMaxCount32 : kMaxCount;
    for (size_t k = 0; k < values.size(); ++k) {
      const int64_t v = static_cast<int64_t>(values[k]);
      if (v < 0 || v > limit)
        return Fail(std::string(name) + "[" + std::to_string(k) + "] = " + std::to_string(v) +
                    " out of range [0, " + std::to_string(limit) + "]");
    }
  }

  // A restored time or angle that later code divides, floors and casts: refused unless finite,
  // since no run saves a NaN or an infinity there (an unset time is a flag, not a NaN).
  void CheckFinite(const char* name, double value) {
    if (loading() && !std::isfinite(value))
      Fail(std::string(name) + " = " + std::to_string(value) + " is not finite");
  }

  // Records an error found while restoring (the first one is kept).
  void Fail(const std::string& message) {
    if (error_.empty()) error_ = message;
  }
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

 private:
  std::string error_;
};

// BeginGroup on construction, EndGroup on destruction.
class ArchiveGroup {
 public:
  ArchiveGroup(Archive& ar, const char* name) : ar_(ar) { ar_.BeginGroup(name); }
  ~ArchiveGroup() { ar_.EndGroup(); }
  ArchiveGroup(const ArchiveGroup&) = delete;
  ArchiveGroup& operator=(const ArchiveGroup&) = delete;

 private:
  Archive& ar_;
};

}  // namespace dem
