// Real-time scheduling requests (core/rt_scheduling.hpp): granted or refused with a reason,
// never an error; a core that does not exist is refused, and the default cores are ones this
// process may use.
#include "tubempc/core/rt_scheduling.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace {

using namespace tubempc;

TEST(RtScheduling, DefaultCoresAreUsableAndDistinctWhereThereAreTwo) {
  const SchedulingRequest r = withDefaultCpus(SchedulingRequest{});
  ASSERT_GE(r.fast.cpu, 0);
  if (std::thread::hardware_concurrency() >= 2) EXPECT_NE(r.mpc.cpu, r.fast.cpu);
  SchedulingRequest fixed;
  fixed.fast.cpu = 0;
  fixed.mpc.cpu = 0;
  EXPECT_EQ(withDefaultCpus(fixed).fast.cpu, 0);  // a chosen core is kept
  EXPECT_EQ(withDefaultCpus(fixed).mpc.cpu, 0);
}

TEST(RtScheduling, GrantsOrSaysWhyNot) {
  ThreadGrant fifo, badCore, normal;
  std::thread([&] {
    fifo = applyToThisThread(ThreadRequest{true, 10, withDefaultCpus({}).fast.cpu});
  }).join();
  if (fifo.policy == "fifo") {
    EXPECT_EQ(fifo.priority, 10);
    EXPECT_TRUE(fifo.refused.empty()) << fifo.refused;
  } else {
    EXPECT_NE(fifo.refused.find("SCHED_FIFO"), std::string::npos) << fifo.refused;
  }
  // The thing the report must catch: a core that is not there.
  std::thread([&] { badCore = applyToThisThread(ThreadRequest{false, 10, 4000}); }).join();
  EXPECT_EQ(badCore.cpu, -1);
  EXPECT_NE(badCore.refused.find("core 4000"), std::string::npos) << badCore.refused;
  std::thread([&] { normal = applyToThisThread(ThreadRequest{false, 10, -1}); }).join();
  EXPECT_EQ(normal.policy, "normal");
  EXPECT_EQ(normal.priority, 0);
  EXPECT_TRUE(normal.refused.empty());
}

TEST(RtScheduling, MemoryLockIsGrantedOrExplained) {
  const std::string why = lockProcessMemory();
  if (why.empty())
    unlockProcessMemory();
  else
    EXPECT_NE(why.find("mlockall"), std::string::npos) << why;
}

TEST(RtScheduling, SleepsToAnAbsoluteDeadline) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::milliseconds(3);
  sleepUntilMonotonicNs(
      std::chrono::duration_cast<std::chrono::nanoseconds>(deadline.time_since_epoch()).count());
  EXPECT_GE(Clock::now(), deadline);  // steady_clock and CLOCK_MONOTONIC share their epoch
  const auto before = Clock::now();
  sleepUntilMonotonicNs(0);  // long past: returns at once
  EXPECT_LT(Clock::now() - before, std::chrono::milliseconds(50));
}

}  // namespace
