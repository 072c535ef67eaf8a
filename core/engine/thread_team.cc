#include "core/engine/thread_team.h"

#include <cassert>

#include "core/engine/flag_wait.h"

namespace dem {

ThreadTeam::ThreadTeam(int threads) : size_(threads) {
  assert(threads >= 1);
  for (int t = 1; t < size_; ++t) workers_.emplace_back([this] { WorkerLoop(); });
}

ThreadTeam::~ThreadTeam() {
  if (workers_.empty()) return;
  stop_.store(true, std::memory_order_relaxed);  // published by the epoch's release
  uint32_t e = epoch_.load(std::memory_order_relaxed) + 1;
  PublishFlag(epoch_, e == 0 ? 1 : e);  // the workers see stop_ and return
  for (std::thread& w : workers_) w.join();
}

void ThreadTeam::RunErased(void* ctx, Fn fn) {
  ctx_ = ctx;
  fn_ = fn;
  uint32_t epoch = epoch_.load(std::memory_order_relaxed) + 1;
  if (epoch == 0) epoch = 1;  // 0 means no task yet
  const uint32_t target = finished_.load(std::memory_order_relaxed) + size_;
  // The claims first: a worker that sees the new epoch must find its shares.
  claims_.store(uint64_t{epoch} << 32, std::memory_order_release);
  PublishFlag(epoch_, epoch);
  RunShares(epoch);
  AwaitFlag(finished_, target);
}

void ThreadTeam::RunShares(uint32_t epoch) {
  uint64_t c = claims_.load(std::memory_order_acquire);
  while ((c >> 32) == epoch && static_cast<int>(c & 0xffffffffu) < size_) {
    if (!claims_.compare_exchange_weak(c, c + 1, std::memory_order_acq_rel)) continue;
    // The claim proves the task is still running (its last share is not finished), so ctx_ and
    // fn_ are still this task's.
    fn_(ctx_, static_cast<int>(c & 0xffffffffu), size_);
    // The caller may sleep on the count: wake it (one load when nobody sleeps), as PublishFlag.
    finished_.fetch_add(1, std::memory_order_seq_cst);
    if (flag_sleepers.load(std::memory_order_seq_cst) > 0) WakeFlagSleepers(finished_);
    c = claims_.load(std::memory_order_acquire);
  }
}

void ThreadTeam::WorkerLoop() {
  uint32_t seen = 0;
  while (true) {
    seen = AwaitChange(epoch_, seen);
    if (stop_.load(std::memory_order_relaxed)) return;
    RunShares(seen);
  }
}

}  // namespace dem
