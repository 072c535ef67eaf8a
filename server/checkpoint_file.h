// Checkpoint files of running jobs (format: docs/checkpoints.md): the RunState of core/run saved
// through an HDF5 Archive under /state, with a header in /checkpoint naming the job and its
// effective spec. Written atomically: a temporary file next to the target, fsynced, renamed over
// the previous checkpoint, and the directory fsynced, so that a crash at any moment leaves either
// the old checkpoint or the new one, complete.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/status.h"
#include "core/engine/archive.h"
#include "core/run/run_simulation.h"
#include "server/provenance.h"

namespace dem {

struct CheckpointHeader {
  // /provenance: the job id, its effective spec and that text's SHA-256 (a checkpoint resumes
  // only the same spec), threads, resumes before this save, the build. Read back are job_id,
  // spec_json, spec_sha256, threads and resumes.
  Provenance provenance;
  // /checkpoint: the state's step, phase and simulated time, for listings and checks.
  int64_t step = 0;
  int64_t phase = 0;
  double time_s = 0.0;
  std::string written_utc;  // ISO 8601
  std::string bed_key;      // SettledBedKey of the job: which jobs may share its settled bed
};

// Writes header and state to `path` atomically. Errors name the path and the cause; the previous
// file at `path`, if any, is then untouched.
Status WriteCheckpoint(const std::string& path, const CheckpointHeader& header, RunState& state);

// A restoring Archive over a checkpoint file's /state, for RunSimulation's `resume`.
class CheckpointReader : public Archive {
 public:
  // Opens the file and reads its header. Errors: NotFound when there is no file, InvalidArgument
  // when it is not a complete checkpoint (the message says what is wrong).
  static StatusOr<std::unique_ptr<CheckpointReader>> Open(const std::string& path);
  ~CheckpointReader() override;

  const CheckpointHeader& header() const { return header_; }

  bool loading() const override { return true; }
  void BeginGroup(const char* name) override;
  void EndGroup() override;
  void Field(const char* name, double& value) override;
  void Field(const char* name, int64_t& value) override;
  void Field(const char* name, std::vector<double>& values) override;
  void Field(const char* name, std::vector<float>& values) override;
  void Field(const char* name, std::vector<Eigen::Vector3d>& values) override;
  void Field(const char* name, std::vector<uint8_t>& values) override;
  void Field(const char* name, std::vector<int32_t>& values) override;
  void Field(const char* name, std::vector<uint32_t>& values) override;
  void Field(const char* name, std::vector<int64_t>& values) override;
  void Field(const char* name, std::vector<uint64_t>& values) override;
  using Archive::Field;

 private:
  CheckpointReader() = default;
  template <class T>
  void ReadVector(const char* name, int64_t mem_type, size_t per_row, std::vector<T>& values);

  CheckpointHeader header_;
  int64_t file_ = -1;
  std::vector<int64_t> groups_;  // open groups, innermost last; groups_[0] = /state
  std::string path_;             // of the current group, for messages
};

}  // namespace dem
