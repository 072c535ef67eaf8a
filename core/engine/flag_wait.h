// How a thread of the step waits for another thread (PairForceCompute::Compute's flags, the
// ThreadTeam's tasks): a short spin, then a sleep on a futex (yields are allowed by the budget
// but not used). Issue 19 item 1: with the cores shared
// (another job, a busy loop), a waiter that spins or yields forever takes the core that the thread
// it waits for needs, and a 2-thread job ran 5.7 times slower than alone; asleep, it gives the core
// back.
#pragma once

#include <atomic>
#include <cstdint>

namespace dem {

// The spin and yield budgets (measured, see flag_wait.cc).
struct FlagWaitBudget {
  int spins;   // pause-instruction spins before the first yield
  int yields;  // sched_yield calls before sleeping on the flag
};
FlagWaitBudget FlagWaitBudgetInUse();

// Returns once flag == value (acquire): spins FlagWaitBudgetInUse().spins times, yields .yields
// times, then sleeps on a futex (the flag itself) until PublishFlag wakes it.
void AwaitFlag(const std::atomic<uint32_t>& flag, uint32_t value);

// Returns the flag's value once it differs from `old` (acquire), waiting as AwaitFlag does.
uint32_t AwaitChange(const std::atomic<uint32_t>& flag, uint32_t old);

// Threads of the process asleep in AwaitFlag or AwaitChange now.
extern std::atomic<int> flag_sleepers;
void WakeFlagSleepers(std::atomic<uint32_t>& flag);  // FUTEX_WAKE on the flag

// flag = value, and wakes whoever sleeps on it: with nobody asleep anywhere in the process, one
// load and no system call. The store and the load are sequentially consistent, as the sleeper's
// count and check are, so that a sleeper cannot miss the value (the futex rechecks it).
inline void PublishFlag(std::atomic<uint32_t>& flag, uint32_t value) {
  flag.store(value, std::memory_order_seq_cst);
  if (flag_sleepers.load(std::memory_order_seq_cst) > 0) WakeFlagSleepers(flag);
}

}  // namespace dem
