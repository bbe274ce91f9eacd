// The threaded real-time mode: TripleBuffer and SeqLock under concurrent stress (a torn value
// would show as unequal entries), and a short two-thread run of runRealtime.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <thread>

#include "tubempc/control/realtime_loop.hpp"
#include "tubempc/control/seqlock.hpp"
#include "tubempc/control/triple_buffer.hpp"

namespace {

using namespace tubempc;

struct Block {
  std::array<std::int64_t, 64> v{};
  void fill(std::int64_t x) { v.fill(x); }
  bool uniform() const {
    for (std::int64_t x : v)
      if (x != v[0]) return false;
    return true;
  }
};

TEST(TripleBuffer, StartsWithThePrototypeAndHandsOverTheNewest) {
  Block proto;
  proto.fill(7);
  TripleBuffer<Block> b(proto);
  EXPECT_FALSE(b.update());
  EXPECT_EQ(b.front().v[0], 7);
  b.back().fill(1);
  b.publish();
  b.back().fill(2);
  b.publish();
  EXPECT_TRUE(b.update());
  EXPECT_EQ(b.front().v[0], 2);  // the newest, 1 was overwritten in flight
  EXPECT_FALSE(b.update());
  EXPECT_EQ(b.front().v[0], 2);
  // The three slots stay distinct: writing back() never changes front().
  for (int i = 3; i < 10; ++i) {
    b.back().fill(i);
    EXPECT_EQ(b.front().v[0], i - 1);
    b.publish();
    EXPECT_TRUE(b.update());
    EXPECT_EQ(b.front().v[0], i);
  }
}

TEST(TripleBuffer, ConcurrentProducerAndConsumerNeverSeeATornValue) {
  constexpr std::int64_t kN = 200000;
  Block proto;
  TripleBuffer<Block> b(proto);
  std::thread producer([&] {
    for (std::int64_t i = 1; i <= kN; ++i) {
      b.back().fill(i);
      b.publish();
    }
  });
  std::int64_t last = 0, switches = 0, torn = 0, backwards = 0, stale = 0;
  while (last < kN) {
    const bool fresh = b.update();
    const Block& f = b.front();
    if (!f.uniform()) ++torn;
    if (fresh) {
      ++switches;
      if (f.v[0] <= last) ++stale;  // every publish carries a new, larger value
    } else if (f.v[0] != last) {
      ++backwards;  // front() changed without update() saying so
    }
    if (f.v[0] < last) ++backwards;
    last = f.v[0];
  }
  producer.join();
  EXPECT_EQ(torn, 0);
  EXPECT_EQ(backwards, 0);
  EXPECT_EQ(stale, 0);
  EXPECT_GE(switches, 1);
  EXPECT_FALSE(b.update());
  EXPECT_EQ(b.front().v[0], kN);
}

struct State {
  std::array<std::uint64_t, 24> v;
};
static_assert(std::is_trivially_copyable_v<State>);

TEST(SeqLock, ConcurrentWriterAndReadersNeverSeeATornValue) {
  constexpr std::uint64_t kN = 100000;
  SeqLock<State> lock(State{});
  EXPECT_EQ(lock.load().v[5], 0u);
  std::atomic<int> torn{0}, backwards{0};
  auto reader = [&] {
    std::uint64_t last = 0;
    while (last < kN) {
      const State s = lock.load();
      for (std::uint64_t x : s.v)
        if (x != s.v[0]) {
          ++torn;
          break;
        }
      if (s.v[0] < last) ++backwards;
      last = s.v[0];
    }
  };
  std::thread r1(reader), r2(reader);
  State s;
  for (std::uint64_t i = 1; i <= kN; ++i) {
    s.v.fill(i);
    lock.store(s);
  }
  r1.join();
  r2.join();
  EXPECT_EQ(torn.load(), 0);
  EXPECT_EQ(backwards.load(), 0);
  EXPECT_EQ(lock.load().v[23], kN);
  EXPECT_EQ(lock.version(), kN + 1);  // the constructor's store counts
}

// The toy controller: the high level publishes a counter (and skips every third sample); the
// low level checks that it only ever sees whole, increasing tubes and reports its time through
// a SeqLock, which the high level reads.
struct Toy {
  std::int64_t id = 0;
  std::array<std::int64_t, 32> copy{};
};

TEST(Realtime, TwoThreadRunPublishesAndKeepsTheFastRate) {
  RealtimeOptions opt;
  opt.finePeriod = 100e-6;
  opt.mpcPeriod = 0.05;
  opt.duration = 0.3;
  struct Shared {
    double t = -1;
    std::int64_t seen = 0;
  };
  SeqLock<Shared> shared(Shared{});

  std::int64_t counter = 0, calls = 0, highBackwards = 0;
  double lastShared = -1;
  auto high = [&](double t, Toy& back) {
    EXPECT_GE(t, 0.0);
    const Shared s = shared.load();  // the newest state of the fast loop
    if (s.t < lastShared) ++highBackwards;
    lastShared = s.t;
    if (++calls % 3 == 0) return false;
    back.id = ++counter;
    back.copy.fill(counter);
    return true;
  };
  std::int64_t lastSeen = 0, torn = 0, backwards = 0, freshCount = 0, freshSame = 0;
  double lastT = -1;
  int timeBackwards = 0;
  auto low = [&](double t, const Toy& front, bool fresh) {
    for (std::int64_t x : front.copy)
      if (x != front.id) ++torn;
    if (front.id < lastSeen) ++backwards;
    if (fresh) {
      ++freshCount;
      if (front.id == lastSeen) ++freshSame;
    }
    if (t < lastT) ++timeBackwards;
    lastT = t;
    lastSeen = front.id;
    shared.store(Shared{t, front.id});
  };
  const RealtimeReport r = runRealtime(opt, Toy{}, high, low);

  EXPECT_EQ(torn, 0);
  EXPECT_EQ(backwards, 0);
  EXPECT_EQ(freshSame, 0);
  EXPECT_EQ(timeBackwards, 0);
  EXPECT_EQ(highBackwards, 0);
  EXPECT_GT(r.fastSteps, 0);
  EXPECT_GE(r.published, 1);
  EXPECT_GE(r.mpcUpdates, 1);
  EXPECT_LE(r.mpcUpdates, 7);  // t = 0, 0.05, .., 0.25 (+1 for slack)
  EXPECT_EQ(r.published + r.rejected, r.mpcUpdates);
  EXPECT_EQ(r.published, counter);
  EXPECT_EQ(r.mpcUpdates, calls);
  EXPECT_GE(lastSeen, 1);
  EXPECT_LE(freshCount, r.published);
  EXPECT_GT(r.fastRateHz, 1e3);
  EXPECT_LE(r.fastRateHz, 1.01e4);  // never faster than the deadlines
  EXPECT_LE(r.fastSteps, 3001);
  EXPECT_EQ(r.periodJitterUs.count, r.fastSteps - 1);
  EXPECT_LE(r.periodJitterUs.median, r.periodJitterUs.max);
  EXPECT_EQ(r.mpcLatencyUs.count, r.mpcUpdates);
  EXPECT_GT(r.mpcLatencyUs.max, 0.0);
  EXPECT_LT(r.overruns, r.fastSteps);
}

TEST(Realtime, ExceptionsStopBothLoopsAndPropagate) {
  RealtimeOptions opt;
  opt.finePeriod = 100e-6;
  opt.mpcPeriod = 0.05;
  opt.duration = 0.3;
  int lowCalls = 0;
  auto throwingHigh = [](double, Toy&) -> bool { throw std::runtime_error("high"); };
  auto countingLow = [&](double, const Toy&, bool) { ++lowCalls; };
  EXPECT_THROW(runRealtime(opt, Toy{}, throwingHigh, countingLow), std::runtime_error);
  EXPECT_LT(lowCalls, 3000);

  int highCalls = 0;
  auto countingHigh = [&](double, Toy&) { return ++highCalls > 0; };
  auto throwingLow = [](double t, const Toy&, bool) {
    if (t > 0.01) throw std::logic_error("low");
  };
  EXPECT_THROW(runRealtime(opt, Toy{}, countingHigh, throwingLow), std::logic_error);
  EXPECT_LE(highCalls, 2);  // stopped long before the 6 samples of a full run
}

TEST(Realtime, LatencyBoundHandsOverOnTimeDropsOverrunsAndAsksTheGuard) {
  // A tube computed from the sample started at t is published at t + bound, not before; a
  // computation that overruns the bound is dropped (deadline miss), and the guard can refuse.
  RealtimeOptions opt;
  opt.finePeriod = 100e-6;
  opt.mpcPeriod = 0.05;
  opt.duration = 0.5;
  opt.latencyBound = 0.02;
  std::atomic<int> calls{0};
  std::atomic<double> handAt{0};
  auto high = [&](double t, Toy& back) {
    const int c = ++calls;
    if (c % 4 == 2) std::this_thread::sleep_for(std::chrono::milliseconds(30));  // overruns
    back.id = c;
    back.copy.fill(c);
    handAt = t + opt.latencyBound;
    return true;
  };
  int guardCalls = 0;
  auto guard = [&](double t, const Toy& back) {
    ++guardCalls;
    EXPECT_GE(t, handAt.load() - 1e-9);  // never before the hand-over instant
    return back.id % 4 != 3;             // refuse some
  };
  int early = 0;
  double seenAt = -1;
  std::int64_t last = 0;
  auto low = [&](double t, const Toy& front, bool fresh) {
    if (fresh && front.id != last) {
      last = front.id;
      seenAt = t;
      if (t < handAt.load() - 1e-9) ++early;
    }
  };
  const RealtimeReport r = runRealtime(opt, Toy{}, high, low, guard);
  EXPECT_EQ(early, 0);
  EXPECT_GE(seenAt, 0.0);
  EXPECT_GE(r.deadlineMisses, 1);
  EXPECT_GE(r.handoverRejects, 1);
  EXPECT_GE(r.published, 1);
  EXPECT_EQ(r.published + r.rejected + r.deadlineMisses + r.handoverRejects, r.mpcUpdates);
  EXPECT_EQ(guardCalls, r.published + r.handoverRejects);
}

// The toy runs' periods: 10 kHz low level, 20 Hz high level.
RealtimeOptions toyOptions(double duration) {
  RealtimeOptions opt;
  opt.finePeriod = 100e-6;
  opt.mpcPeriod = 0.05;
  opt.duration = duration;
  return opt;
}

// The low level's rate as the guarantee sees it: a low() that stalls once for 5 ms makes one
// interval longer than a 1 ms bound (a hold fault, and the longest hold is that stall); the
// same run without a bound counts none. The stall is the thing the counter must catch.
TEST(Realtime, AStalledFastStepIsAHoldFault) {
  RealtimeOptions opt = toyOptions(0.2);
  auto high = [](double, Toy&) { return false; };
  for (const double bound : {1e-3, 0.0}) {
    opt.maxHold = bound;
    int calls = 0;
    auto low = [&](double, const Toy&, bool) {
      if (++calls == 100) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    };
    const RealtimeReport r = runRealtime(opt, Toy{}, high, low);
    EXPECT_GE(r.longestHoldUs, 5000.0);
    if (bound > 0) {
      EXPECT_GE(r.holdFaults, 1);
      EXPECT_LE(r.holdFaults, 3);  // the stall, and at most a scheduling hiccup or two
    } else {
      EXPECT_EQ(r.holdFaults, 0);
    }
  }
}

// Each thread reports what it asked for and what it got; a refusal carries its reason, and
// a run that asked for nothing gets the normal scheduler with no refusal.
TEST(Realtime, ReportsTheSchedulingEachThreadGot) {
  RealtimeOptions opt = toyOptions(0.1);
  auto high = [](double, Toy&) { return false; };
  auto low = [](double, const Toy&, bool) {};
  const RealtimeReport asked = runRealtime(opt, Toy{}, high, low);
  for (const ThreadGrant* g : {&asked.scheduling.fast, &asked.scheduling.mpc}) {
    if (g->policy == "fifo") {
      EXPECT_GE(g->priority, 1);
    } else {
      EXPECT_FALSE(g->refused.empty());
    }
  }
  if (asked.scheduling.fast.policy == "fifo" && asked.scheduling.mpc.policy == "fifo")
    EXPECT_GT(asked.scheduling.fast.priority, asked.scheduling.mpc.priority);
  EXPECT_GE(asked.scheduling.asked.fast.cpu, 0);  // the default picks a core
  EXPECT_TRUE(asked.scheduling.memoryLocked || !asked.scheduling.memoryRefused.empty());

  opt.scheduling.fast.realtime = opt.scheduling.mpc.realtime = false;
  opt.scheduling.fast.cpu = opt.scheduling.mpc.cpu = -1;
  opt.scheduling.lockMemory = false;
  const SchedulingRequest none = withDefaultCpus(opt.scheduling);
  const RealtimeReport normal = runRealtime(opt, Toy{}, high, low);
  EXPECT_EQ(normal.scheduling.fast.policy, "normal");
  EXPECT_EQ(normal.scheduling.mpc.policy, "normal");
  EXPECT_EQ(normal.scheduling.fast.cpu, none.fast.cpu);  // pinned where a core was chosen
  EXPECT_FALSE(normal.scheduling.memoryLocked);
  EXPECT_TRUE(normal.scheduling.memoryRefused.empty());
}

TEST(Realtime, RejectsBadOptions) {
  auto high = [](double, Toy&) { return false; };
  auto low = [](double, const Toy&, bool) {};
  for (RealtimeOptions o :
       {RealtimeOptions{0, 0.2, 1}, RealtimeOptions{1e-4, -1, 1}, RealtimeOptions{1e-4, 0.2, 0},
        RealtimeOptions{0.5, 0.2, 1}, RealtimeOptions{std::nan(""), 0.2, 1},
        RealtimeOptions{1e-4, 0.2, 1, 0.2}, RealtimeOptions{1e-4, 0.2, 1, -0.01}})
    EXPECT_THROW(runRealtime(o, Toy{}, high, low), InvalidInput);
  RealtimeOptions shortHold{1e-4, 0.2, 1};
  shortHold.maxHold = 5e-5;  // shorter than the fine period: no step could keep it
  EXPECT_THROW(runRealtime(shortHold, Toy{}, high, low), InvalidInput);
  RealtimeOptions badPriority{1e-4, 0.2, 1};
  badPriority.scheduling.fast.priority = 100;
  EXPECT_THROW(runRealtime(badPriority, Toy{}, high, low), InvalidInput);
}

}  // namespace
