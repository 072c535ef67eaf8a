// Runs a command (no shell) and collects its exit status and output: how the Slurm backend talks
// to sbatch, squeue and scancel. posix_spawn, not fork, since demd has many threads.
#pragma once

#include <string>
#include <vector>

#include "common/status.h"

namespace dem {

struct CommandResult {
  int exit_code = -1;  // 128 + N when killed by signal N
  std::string out;     // stdout
  std::string err;     // stderr
};

// Fails (UNAVAILABLE) only when the command cannot be started or outlives `timeout_s` (it is then
// killed); a nonzero exit is a CommandResult for the caller to judge.
StatusOr<CommandResult> RunCommand(const std::vector<std::string>& argv, double timeout_s = 60);

// The command line for messages and logs, each argument quoted where it needs it.
std::string CommandLine(const std::vector<std::string>& argv);

}  // namespace dem
