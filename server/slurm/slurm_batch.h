// The Slurm backend's dealings with Slurm, as pure functions of their inputs: the batch script,
// the sbatch command line, and the parsing of what sbatch and squeue print. The JobQueue's loop
// that drives them is server/job_queue_slurm.cc; docs/scale.md explains the whole path.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/status.h"

namespace dem {

// `demd serve --backend slurm --slurm-*`.
struct SlurmOptions {
  std::string partition;                // --partition; empty: the cluster's default
  std::string account;                  // --account; empty: the user's default
  std::vector<std::string> extra_args;  // appended to every sbatch, e.g. --qos=long
  std::string demd_path;                // the demd the batch jobs run; on the shared file system
  double max_time_s = 7 * 86400.0;      // cap of a batch job's --time
  // Slurm signals the batch job this long before its time limit; demd run then checkpoints and
  // exits 75, and demd submits the job again. Must exceed the time one checkpoint takes.
  double signal_margin_s = 120.0;
  double poll_interval_s = 2.0;  // between squeue calls
  // Particle-steps/s per thread assumed for the time limit before any job has run here.
  double assumed_particle_steps_per_thread_s = 1e6;
  // The commands (tests may point them elsewhere).
  std::string sbatch = "sbatch", squeue = "squeue", scancel = "scancel", sacct = "sacct";
};

// What one batch job (or job array) of demd jobs asks of Slurm.
struct BatchRequest {
  std::vector<std::string> job_ids;  // one: a plain batch job; more: an array, task i = job_ids[i]
  int cpus_per_task = 1;
  int64_t memory_mb = 0;
  int64_t time_minutes = 0;
};

// The files of one demd job on the shared data dir (DATA_DIR/slurm/ID/).
struct BatchJobFiles {
  std::string dir, spec, events, log, exit_code;
};
BatchJobFiles FilesOf(const std::string& data_dir, const std::string& job_id);

// The script every batch job runs (DATA_DIR/slurm/run-job.sh): `demd run` of the job named by its
// argument (or, for an array task, by line SLURM_ARRAY_TASK_ID+1 of the file after '@'), with the
// job's checkpoint, result and events on the data dir; it forwards SIGTERM to demd run and writes
// demd run's exit code to the job's exit_code file, so that demd learns how the run ended even
// where Slurm keeps no accounting.
std::string BatchScript(const std::string& data_dir, const std::string& demd_path,
                        double checkpoint_interval_s, int64_t max_particles,
                        int64_t max_wall_particles);

// sbatch's arguments (without the command itself) for `request`, submitting `script`; an array
// reads its task ids from `array_map`.
std::vector<std::string> SbatchArgs(const SlurmOptions& options, const BatchRequest& request,
                                    const std::string& data_dir, const std::string& script,
                                    const std::string& array_map);

// The job id in `sbatch --parsable` output ("123" or "123;cluster").
StatusOr<std::string> ParseSbatchOutput(const std::string& out);

// A Slurm job (or array task) as squeue prints it with -o "%i|%T|%r".
struct SlurmJobStatus {
  std::string state;   // PENDING, RUNNING, COMPLETED, TIMEOUT, OUT_OF_MEMORY, ...
  std::string reason;  // why it is pending, or why it ended ("None" when none)
};
// By job id ("123", "123_4"); lines that are not three fields are skipped. An array whose pending
// tasks squeue folds ("123_[5-9]") is unfolded.
std::map<std::string, SlurmJobStatus> ParseSqueue(const std::string& out);

enum class SlurmPhase { kPending, kRunning, kEnded };
SlurmPhase PhaseOf(const std::string& state);

// Minutes of --time for a job of `eta_s`: 1.5 x ETA + 10 min, at most options.max_time_s, at
// least 1. A short estimate costs a resubmission, not the job.
int64_t TimeLimitMinutes(double eta_s, const SlurmOptions& options);
// MB of --mem for a job whose estimate is `estimate_bytes`: 1.25 x plus 256 MiB for the process.
int64_t MemoryMb(int64_t estimate_bytes);

}  // namespace dem
