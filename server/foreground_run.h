// `demd run`: one job in the foreground, no network, through the same code a worker uses. With
// --checkpoint it saves the job every interval and at each phase change, resumes from the file
// when it exists, and on SIGTERM or SIGINT saves and exits with kExitCheckpointed, so that a batch
// system can stop it at a wall-clock limit and start the same command again.
#pragma once

#include <cstdint>
#include <string>

namespace dem {

// Exit codes of `demd run` (also in its --help).
enum RunExitCode : int {
  kRunOk = 0,             // result written
  kRunJobFailed = 1,      // a stability guard or the result write failed
  kRunUsage = 2,          // unreadable or invalid spec, unusable checkpoint, bad flag
  kRunStopped = 3,        // stopped by SIGTERM/SIGINT without --checkpoint: nothing saved
  kRunCheckpointed = 75,  // stopped by SIGTERM/SIGINT and checkpointed: run me again (EX_TEMPFAIL)
};

struct ForegroundOptions {
  std::string spec_path;
  std::string out_path = "result.h5";
  int threads = 0;
  bool unchecked_fidelity = false;
  int64_t max_particles = 2'000'000;
  int64_t max_wall_particles = 3'000'000;
  std::string checkpoint_path;         // empty: no checkpoints
  double checkpoint_interval_s = 600;  // wall time between checkpoints
  // Appends each progress report and frame as a JobEvent JSON line (run_events.h); empty: none.
  // The Slurm backend of demd streams a batch job's progress to watchers through this file.
  std::string events_path;
  std::string job_id = "run";  // in /provenance and the checkpoint (demd's id of a batch job)
};

// Installs the SIGTERM/SIGINT handler, runs the job, returns the exit code.
int RunForeground(const ForegroundOptions& options);

}  // namespace dem
