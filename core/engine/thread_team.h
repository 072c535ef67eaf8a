// A fixed team of threads that runs one task of `size()` shares at a time: the per-step parallel
// work of World (the drift, the pair and wall loop, the rough wall's rebuild test) without an
// OpenMP parallel region per phase. Issue 19 item 1, measured in bench/RESULTS.md "Contention":
//  - demd runs OpenMP with passive waits, or a 2-thread job collapses beside one CPU-bound
//    process; but then each region's fork and join is a futex round trip, and the two or three
//    regions of a step cost 11% of the throughput on idle cores. The team's threads wait for the
//    next task with the pair loop's own wait (core/engine/flag_wait.h: a few microseconds of
//    spinning, a few yields, then a futex), so that on idle cores the next task arrives while they
//    spin, and on busy cores they sleep and give the core back.
//  - A share is not tied to a thread: the threads claim shares in order, so that when one thread
//    is off its core (another process has it) the others run its share instead of waiting for it.
//    A task's arithmetic depends on the share index only, never on which thread ran it, so the
//    results stay bit-identical for a given size() whatever the scheduling.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <type_traits>
#include <vector>

namespace dem {

class ThreadTeam {
 public:
  // `threads` >= 1 shares per task, run by the caller of Run and threads - 1 workers started here
  // (which inherit the creating thread's scheduling priority, as OpenMP's do).
  explicit ThreadTeam(int threads);
  ~ThreadTeam();
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  int size() const { return size_; }

  // Runs f(s, size()) once for every share s in [0, size()) and returns once all have returned.
  // Shares are claimed in increasing order, so when share s starts, every share below s has
  // started (a share may wait for lower ones, never for higher ones). Writes made before Run are
  // visible to every share, and every share's writes are visible after it. One Run at a time per
  // team; f must not throw.
  template <class F>
  void Run(F&& f) {
    if (size_ == 1) {
      f(0, 1);
      return;
    }
    using Task = std::remove_reference_t<F>;
    RunErased(const_cast<void*>(static_cast<const void*>(&f)),
              [](void* ctx, int s, int n) { (*static_cast<Task*>(ctx))(s, n); });
  }

 private:
  using Fn = void (*)(void*, int, int);
  void RunErased(void* ctx, Fn fn);
  // Claims and runs shares of the task of `epoch` until none is left.
  void RunShares(uint32_t epoch);
  void WorkerLoop();

  int size_;
  // The task: its epoch (0 = none yet; the workers wake when it changes), its function, and the
  // claims, epoch << 32 | next share, so that a thread late for one task cannot claim a share of
  // the next. Each on its own cache line.
  alignas(64) std::atomic<uint32_t> epoch_{0};
  void* ctx_ = nullptr;
  Fn fn_ = nullptr;
  // Set before the last epoch, which makes the workers return. Atomic: a worker late for the last
  // task may read it while the destructor writes it.
  std::atomic<bool> stop_{false};
  alignas(64) std::atomic<uint64_t> claims_{0};
  alignas(64) std::atomic<uint32_t> finished_{0};  // shares finished, over all tasks (wraps)
  std::vector<std::thread> workers_;
};

}  // namespace dem
