// The flag waits of the pair loop (core/engine/flag_wait.h): a waiter that has gone to sleep is
// woken by PublishFlag, one that arrives late returns at once, and the spin is short.
#include "core/engine/flag_wait.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace dem {
namespace {

TEST(FlagWaitTest, SleepingWaiterIsWokenByPublish) {
  std::atomic<uint32_t> flag{0};
  std::atomic<bool> returned{false};
  for (uint32_t epoch = 1; epoch <= 3; ++epoch) {
    returned = false;
    std::thread waiter([&] {
      AwaitFlag(flag, epoch);
      returned = true;
    });
    // Long past the spins and yields: the waiter sleeps on the futex by now.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_FALSE(returned);
    PublishFlag(flag, epoch);
    waiter.join();
    EXPECT_TRUE(returned);
  }
}

TEST(FlagWaitTest, PublishedFlagReturnsAtOnceAndOtherValuesWait) {
  std::atomic<uint32_t> flag{0};
  PublishFlag(flag, 7);
  AwaitFlag(flag, 7);  // no wait
  std::atomic<bool> returned{false};
  std::thread waiter([&] {
    AwaitFlag(flag, 9);  // 8 first: a value other than the one awaited does not release it
    returned = true;
  });
  PublishFlag(flag, 8);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(returned);
  PublishFlag(flag, 9);
  waiter.join();
  EXPECT_TRUE(returned);
}

TEST(FlagWaitTest, AwaitChangeReturnsTheNewValueAndSleepersAreCounted) {
  std::atomic<uint32_t> flag{4};
  EXPECT_EQ(AwaitChange(flag, 3), 4u);  // already different: at once
  uint32_t seen = 0;
  std::thread waiter([&] { seen = AwaitChange(flag, 4); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(flag_sleepers.load(), 1);  // past its spins: asleep on the futex
  PublishFlag(flag, 11);
  waiter.join();
  EXPECT_EQ(seen, 11u);
  EXPECT_EQ(flag_sleepers.load(), 0);
}

TEST(FlagWaitTest, SpinIsBrief) {
  // Tens of microseconds of pause instructions and no yields (flag_wait.cc says why).
  EXPECT_LE(FlagWaitBudgetInUse().spins, 1024);
  EXPECT_EQ(FlagWaitBudgetInUse().yields, 0);
}

}  // namespace
}  // namespace dem
