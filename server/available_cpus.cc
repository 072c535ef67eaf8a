#include "server/available_cpus.h"

#include <sched.h>

#include <cstdlib>
#include <thread>

namespace dem {
namespace {

// A positive integer, else 0 (unset, empty, "2x", "-1" and absurd values are not a grant).
int PositiveInt(const char* text) {
  if (text == nullptr || *text == '\0') return 0;
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  return (*end == '\0' && v > 0 && v <= 1 << 16) ? static_cast<int>(v) : 0;
}

}  // namespace

CpuGrant GrantedCpus(int affinity_cpus, const char* omp_num_threads,
                     const char* slurm_cpus_per_task) {
  CpuGrant g{std::max(1, affinity_cpus), "affinity mask"};
  for (const auto& [value, name] :
       {std::pair{PositiveInt(omp_num_threads), "OMP_NUM_THREADS"},
        std::pair{PositiveInt(slurm_cpus_per_task), "SLURM_CPUS_PER_TASK"}}) {
    if (value > 0 && value < g.cpus) g = {value, name};
  }
  return g;
}

CpuGrant GrantedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  int affinity = 0;
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    affinity = CPU_COUNT(&set);
  } else {
    affinity = static_cast<int>(std::thread::hardware_concurrency());  // no mask: the host's
  }
  return GrantedCpus(affinity, std::getenv("OMP_NUM_THREADS"), std::getenv("SLURM_CPUS_PER_TASK"));
}

}  // namespace dem
