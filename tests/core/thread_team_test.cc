// The step's thread team (core/engine/thread_team.h): every share of a task runs once, the writes
// of a task are visible after Run, and a share that waits for a lower one (as the pair loop's
// do) completes, whatever thread runs it.
#include "core/engine/thread_team.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "core/engine/flag_wait.h"

namespace dem {
namespace {

TEST(ThreadTeamTest, EveryShareRunsOncePerTask) {
  for (int threads : {1, 2, 3, 5}) {
    ThreadTeam team(threads);
    EXPECT_EQ(team.size(), threads);
    std::vector<int> runs(threads, 0);  // plain ints: written by the shares, read after Run
    for (int task = 0; task < 2000; ++task) {
      team.Run([&](int s, int n) {
        EXPECT_EQ(n, threads);
        ++runs[s];
      });
    }
    for (int s = 0; s < threads; ++s)
      EXPECT_EQ(runs[s], 2000) << threads << " threads, share " << s;
  }
}

TEST(ThreadTeamTest, ShareWaitingForALowerOneCompletes) {
  // The pair loop's pattern: share s adds what shares below it published. Share 0 is slow
  // (sleeps past every spin), so the others sleep on its flag; the task must still finish, and
  // every share sees what the lower ones wrote.
  ThreadTeam team(3);
  for (uint32_t task = 1; task <= 20; ++task) {
    struct alignas(64) Slot {
      std::atomic<uint32_t> flag{0};
      int value = 0;
    };
    std::vector<Slot> slots(3);
    std::vector<int> sums(3, -1);
    team.Run([&](int s, int) {
      if (s == 0) std::this_thread::sleep_for(std::chrono::milliseconds(task % 4 == 0 ? 5 : 0));
      int sum = 0;
      for (int u = 0; u < s; ++u) {
        AwaitFlag(slots[u].flag, task);
        sum += slots[u].value;
      }
      slots[s].value = s + 1;
      PublishFlag(slots[s].flag, task);
      sums[s] = sum;
    });
    EXPECT_EQ(sums[0], 0);
    EXPECT_EQ(sums[1], 1);
    EXPECT_EQ(sums[2], 3);
  }
}

TEST(ThreadTeamTest, IdleTeamSleepsAndIsDestroyedPromptly) {
  for (int k = 0; k < 20; ++k) {
    ThreadTeam team(2);
    int x = 0;
    team.Run([&](int s, int) {
      if (s == 1) x = 42;
    });
    EXPECT_EQ(x, 42);
    if (k == 0) {
      // Past the spins, the idle worker sleeps on the futex rather than holding its core.
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      EXPECT_GE(flag_sleepers.load(), 1);
    }
  }  // each destructor stops and joins its worker
  EXPECT_EQ(flag_sleepers.load(), 0);
}

}  // namespace
}  // namespace dem
