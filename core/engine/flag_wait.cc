#include "core/engine/flag_wait.h"

#include <thread>

namespace dem {
namespace {

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

// The budgets, measured on bench-4mm (bench/RESULTS.md, "Contention (issue 19, item 1)"):
// the wait of thread 1 for thread 0 (7,000 force calls of a 2-thread job, another engineer's job
// on the cores) either ends at once or within a few microseconds (71% at the first load, 2%
// between 1 and 16,384 spins) or lasts longer than 16,384 spins (27%: thread 0 was preempted),
// so spinning longer than a few microseconds buys nothing and takes the core from thread 0.
// 256 spins of a pause (20-35 ns each on the AMD EPYC of bench/RESULTS.md) is 5-9 us; a yield
// then lets a runnable thread of this core go first (about 1 us when there is none), and the
// futex sleep gives the core away until PublishFlag.
constexpr FlagWaitBudget kBudget{256, 4};

}  // namespace

FlagWaitBudget FlagWaitBudgetInUse() { return kBudget; }

void AwaitFlag(const std::atomic<uint32_t>& flag, uint32_t value) {
  for (int i = 0; i < kBudget.spins; ++i) {
    if (flag.load(std::memory_order_acquire) == value) return;
    CpuRelax();
  }
  for (int i = 0; i < kBudget.yields; ++i) {
    if (flag.load(std::memory_order_acquire) == value) return;
    std::this_thread::yield();
  }
  for (uint32_t seen; (seen = flag.load(std::memory_order_acquire)) != value;)
    flag.wait(seen, std::memory_order_acquire);
}

}  // namespace dem
