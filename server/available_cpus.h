// How many CPUs this process was granted: what a job's default thread count comes from. Never the
// host's core count, which a batch job, a container or `taskset` does not own: on a 2-core machine
// a Slurm job given one CPU still sees nproc = 2, and two threads there fight for one core at every
// step barrier (measured 20x slower, server/spec_validation.cc).
#pragma once

#include <string>

namespace dem {

struct CpuGrant {
  int cpus = 1;        // at least 1
  std::string source;  // what decided it, for the log: "affinity mask", "SLURM_CPUS_PER_TASK", ...
};

// The smallest of: the CPUs in the affinity mask (`affinity_cpus`; taskset, cpusets, Slurm's
// binding), OMP_NUM_THREADS and SLURM_CPUS_PER_TASK (each when set to a positive integer; other
// values are ignored). Null means unset.
CpuGrant GrantedCpus(int affinity_cpus, const char* omp_num_threads,
                     const char* slurm_cpus_per_task);

// The same for this process: sched_getaffinity and the environment.
CpuGrant GrantedCpus();

}  // namespace dem
