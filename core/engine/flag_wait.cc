#include "core/engine/flag_wait.h"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <climits>
#include <cstdlib>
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

// The budgets, measured on bench-4mm at 2 threads (bench/RESULTS.md "Contention (issue 19,
// item 1)"). Most waits end at once or within microseconds; the rest last as long as the thread
// waited for is off its core (hundreds of microseconds or more), so spinning longer than about
// 20 us buys nothing and takes the core it needs. 1,024 pauses (20-35 ns each on the AMD EPYC
// there) is 20-35 us: on idle cores 256 spins lost 4% more throughput and 4,096 gained nothing,
// and beside two busy loops 4,096 lost a fifth. No yields: on a core shared with a CPU-bound
// process a yield can hand it over for the rest of a scheduler slice (milliseconds); with 4
// yields a 2-thread job beside two busy loops ran at a third of its speed without them.
constexpr FlagWaitBudget kBudget{1024, 0};

// DEM_WAIT_SPINS and DEM_WAIT_YIELDS override the budgets, for benchmarks only
// (bench/contention.sh).
FlagWaitBudget ReadBudget() {
  FlagWaitBudget b = kBudget;
  if (const char* s = std::getenv("DEM_WAIT_SPINS")) b.spins = std::atoi(s);
  if (const char* s = std::getenv("DEM_WAIT_YIELDS")) b.yields = std::atoi(s);
  return b;
}
const FlagWaitBudget budget = ReadBudget();

// Sleeps while flag == old. A raw futex, not std::atomic::wait: libstdc++'s wait yields a few
// times before its futex, and on a core shared with a CPU-bound process a yield can hand the core
// over for the rest of a scheduler slice (milliseconds) even when the flag changes microseconds
// later.
void SleepWhile(const std::atomic<uint32_t>& flag, uint32_t old) {
  flag_sleepers.fetch_add(1, std::memory_order_seq_cst);
  while (flag.load(std::memory_order_seq_cst) == old)
    syscall(SYS_futex, reinterpret_cast<const uint32_t*>(&flag), FUTEX_WAIT_PRIVATE, old, nullptr,
            nullptr, 0);
  flag_sleepers.fetch_sub(1, std::memory_order_seq_cst);
}

}  // namespace

std::atomic<int> flag_sleepers{0};

void WakeFlagSleepers(std::atomic<uint32_t>& flag) {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&flag), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr,
          nullptr, 0);
}

FlagWaitBudget FlagWaitBudgetInUse() { return budget; }

void AwaitFlag(const std::atomic<uint32_t>& flag, uint32_t value) {
  for (int i = 0; i < budget.spins; ++i) {
    if (flag.load(std::memory_order_acquire) == value) return;
    CpuRelax();
  }
  for (int i = 0; i < budget.yields; ++i) {
    if (flag.load(std::memory_order_acquire) == value) return;
    std::this_thread::yield();
  }
  for (uint32_t seen; (seen = flag.load(std::memory_order_acquire)) != value;)
    SleepWhile(flag, seen);
}

uint32_t AwaitChange(const std::atomic<uint32_t>& flag, uint32_t old) {
  uint32_t v;
  for (int i = 0; i < budget.spins; ++i) {
    if ((v = flag.load(std::memory_order_acquire)) != old) return v;
    CpuRelax();
  }
  for (int i = 0; i < budget.yields; ++i) {
    if ((v = flag.load(std::memory_order_acquire)) != old) return v;
    std::this_thread::yield();
  }
  SleepWhile(flag, old);
  return flag.load(std::memory_order_acquire);
}

}  // namespace dem
