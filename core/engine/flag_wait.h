// How a thread of the pair loop waits for another thread's flag (PairForceCompute::Compute): a
// short spin, a few yields, then a sleep on a futex. Issue 19 item 1: with the cores shared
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
// times, then sleeps in std::atomic::wait (a futex on Linux) until PublishFlag wakes it.
void AwaitFlag(const std::atomic<uint32_t>& flag, uint32_t value);

// flag = value (release), and wakes whoever sleeps on it. With nobody asleep, libstdc++'s notify
// is one load of its waiter count (no system call): for a 32-bit atomic the futex is the flag
// itself (a 64-bit one would go through a shared proxy counter, a read-modify-write per call).
inline void PublishFlag(std::atomic<uint32_t>& flag, uint32_t value) {
  flag.store(value, std::memory_order_release);
  flag.notify_all();
}

}  // namespace dem
