// The checkpointing of one job, shared by demd's workers and `demd run`: when to save (every
// interval of wall time; the run protocol adds each phase change), where (one file per job,
// replaced atomically), and whether an existing file may resume this job (same effective spec).
// A failed save is logged and retried at the next interval; it never fails the job.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "common/status.h"
#include "core/run/run_simulation.h"
#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"
#include "server/checkpoint_file.h"

namespace dem {

// "30s", "10min", "2h", "1.5h", "250ms", or bare seconds. Errors name the text and the forms.
StatusOr<double> ParseDurationSeconds(std::string_view text);

// What a settled bed depends on, hashed: the scene (tumbler, fill, packing, size distribution,
// seed, wall), the contact law and its time step, the settling limit, the thread count and the
// build (git commit and ISA level). Jobs with the same key settle to the same bits, whatever their
// rpm, warm-up and window.
std::string SettledBedKey(const SimConfig& config);

class JobCheckpointer {
 public:
  // `spec`: the job as submitted (its effective form, every default filled in, identifies it).
  // `beds_dir`: where settled beds are shared between jobs (BEDS/<key>.h5); empty: not shared.
  JobCheckpointer(std::string path, double interval_s, std::string job_id, const v1::JobSpec& spec,
                  const SimConfig& config, std::string beds_dir = "");

  // The existing checkpoint of this job, ready to resume from; null when there is none, or when it
  // is damaged or belongs to another spec (logged; it is then replaced by the next save).
  std::unique_ptr<CheckpointReader> OpenForResume();
  // Why OpenForResume did not use an existing file (empty when there was none or it was used).
  const std::string& rejected() const { return rejected_; }

  // The settled bed another job with the same SettledBedKey saved, to start the warm-up from
  // (settling skipped, bit-identical to settling here); null when there is none.
  std::unique_ptr<CheckpointReader> OpenSettledBed();
  const std::string& bed_path() const { return bed_path_; }

  // True once interval_s of wall time has passed since the last save (or the start).
  bool Due() const;
  void Save(RunState& state);
  // After the job ended: its checkpoint is no longer needed.
  void Remove();

  const std::string& path() const { return path_; }
  int64_t resumes() const { return resumes_; }
  void set_resumes(int64_t resumes) { resumes_ = resumes; }
  int64_t saves() const { return saves_; }
  int64_t last_step() const { return last_step_; }
  double last_time_s() const { return last_time_s_; }
  const std::string& spec_sha256() const { return header_.provenance.spec_sha256; }

 private:
  void ShareSettledBed();

  std::string path_;
  std::string bed_path_;  // empty: beds not shared
  std::string rejected_;
  double interval_s_;
  CheckpointHeader header_;
  std::chrono::steady_clock::time_point last_save_;
  int64_t resumes_ = 0;
  int64_t saves_ = 0;
  int64_t last_step_ = 0;
  double last_time_s_ = 0.0;
};

}  // namespace dem
