// The threaded real-time mode: the hierarchical controller of the paper (Fig. 1) on two
// threads. The MPC thread calls the high level every mpcPeriod and publishes its tube through
// a TripleBuffer; the fast thread calls the low level every finePeriod with the newest
// published tube. Both ask for real-time scheduling (core/rt_scheduling.hpp): the fast
// thread SCHED_FIFO on a core of its own, above the MPC thread, and memory locked. Granted,
// the fast thread sleeps to each absolute deadline (clock_nanosleep, TIMER_ABSTIME): at FIFO
// the wake-up is prompt, and a thread that spun at FIFO would take its core from everything
// else, the kernel's own per-core work included. Refused, it spins on steady_clock, the best
// the normal scheduler allows. Neither loop locks or allocates: the sample vectors are
// reserved before the threads start, and percentiles are taken after both end. The state the
// fast loop hands back to the high level is the caller's business (SeqLock).
// With a latency bound d > 0 (docs/handover.md), a tube computed from the state read at t is
// handed over at exactly t + d: the MPC thread sleeps until then, asks guard() (the state is
// inside the new tube), and publishes; a computation that ends after t + d is dropped and
// counted as a deadline miss, and the low level goes on with its tube (or its backup tail).
// With a longest hold h > 0 (docs/realtime.md, "The low level's rate"), every interval
// between two low-level steps longer than h is a hold fault: the tube's guarantee assumes the
// law is applied at least that often.
#pragma once
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <latch>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "tubempc/control/triple_buffer.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/core/rt_scheduling.hpp"
#include "tubempc/core/stats.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace tubempc {

struct RealtimeOptions {
  double finePeriod = 20e-6;     ///< s, low-level period
  double mpcPeriod = 0.2;        ///< s, high-level period
  double duration = 2.0;         ///< s, wall-clock length of the run
  double latencyBound = 0.0;     ///< s, hand-over at (start of the sample) + this; 0: at once
  double maxHold = 0.0;          ///< s, longest interval between two low-level steps; 0: none
  SchedulingRequest scheduling;  ///< what the two threads ask of the operating system
};

struct RealtimeReport {
  double fastRateHz = 0;        ///< fast steps per second, from the measured periods
  Percentiles periodJitterUs;   ///< |actual period - finePeriod| of each fast step, us
  Percentiles mpcLatencyUs;     ///< from the start to the end of each high() call, us
  int fastSteps = 0;            ///< low() calls
  int mpcUpdates = 0;           ///< high() calls
  int published = 0;            ///< high() returned true: the tube was handed over
  int rejected = 0;             ///< high() returned false: the low level kept its tube
                                ///< (published + rejected + deadlineMisses + handoverRejects
                                ///< = mpcUpdates)
  int overruns = 0;             ///< fast steps that started late by more than one finePeriod
  int mpcOverruns = 0;          ///< MPC samples that started late by more than one mpcPeriod
  int deadlineMisses = 0;       ///< high() returned true after its latency bound: dropped
  int handoverRejects = 0;      ///< guard() refused the tube at its hand-over instant
  int holdFaults = 0;           ///< intervals between two fast steps longer than maxHold
  double longestHoldUs = 0;     ///< the longest interval between two fast steps, us
  long fastPageFaults = 0;      ///< page faults of the fast thread during its loop
  long mpcPageFaults = 0;       ///< page faults of the MPC thread during its loop
  SchedulingReport scheduling;  ///< what the threads asked for and got
};

/// The default hand-over guard: accept every tube.
struct AcceptEveryTube {
  template <class Tube>
  bool operator()(double, const Tube&) const {
    return true;
  }
};

namespace detail {

/// Tells the core a spin-wait is going on (saves power, yields to a hyperthread sibling).
inline void cpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

inline void checkRealtimeOptions(const RealtimeOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(o.finePeriod)) throw InvalidInput("realtime: finePeriod must be > 0");
  if (!positive(o.mpcPeriod)) throw InvalidInput("realtime: mpcPeriod must be > 0");
  if (!positive(o.duration)) throw InvalidInput("realtime: duration must be > 0");
  if (o.finePeriod > o.mpcPeriod) throw InvalidInput("realtime: finePeriod > mpcPeriod");
  if (!(o.latencyBound >= 0 && o.latencyBound < o.mpcPeriod))
    throw InvalidInput("realtime: the latency bound must be in [0, mpcPeriod)");
  if (o.duration / o.finePeriod > 1e9) throw InvalidInput("realtime: too many fast steps");
  if (!(std::isfinite(o.maxHold) && (o.maxHold == 0 || o.maxHold >= o.finePeriod)))
    throw InvalidInput("realtime: the longest hold must be 0 (none) or >= finePeriod");
  for (const ThreadRequest* t : {&o.scheduling.fast, &o.scheduling.mpc})
    if (t->realtime && !(t->priority >= 1 && t->priority <= 99))
      throw InvalidInput("realtime: a SCHED_FIFO priority must be in 1..99");
}

}  // namespace detail

/// Runs the two loops for options.duration seconds and reports their timing.
///   high(double t, Tube& back) -> bool   on the MPC thread at t = 0, mpcPeriod, 2 mpcPeriod..
///       (t = seconds since the start on steady_clock, read when the call starts); it fills
///       back and returns true to publish it. back holds stale data: rewrite all of it.
///   guard(double t, const Tube& back) -> bool   with a latency bound d, on the MPC thread at
///       the hand-over instant t (>= start + d): true publishes back, false drops it.
///   low(double t, const Tube& front, bool fresh)   on the fast thread every finePeriod;
///       front is the newest published tube (the prototype until the first publish) and
///       fresh is true on the first step that sees it.
/// Missed deadlines are skipped, not replayed in a burst. An exception thrown by either
/// callable stops both loops and is rethrown here. Throws InvalidInput for bad options.
/// The calling thread only starts, locks memory for and joins the two threads: its own
/// scheduling is left as it was.
template <class Tube, class HighLevel, class LowLevel, class Guard = AcceptEveryTube>
RealtimeReport runRealtime(const RealtimeOptions& o, const Tube& prototype, HighLevel& high,
                           LowLevel& low, Guard&& guard = Guard{}) {
  using Clock = std::chrono::steady_clock;
  detail::checkRealtimeOptions(o);
  const auto fine = std::max(Clock::duration(1), std::chrono::duration_cast<Clock::duration>(
                                                     std::chrono::duration<double>(o.finePeriod)));
  const auto slow =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.mpcPeriod));
  const auto length =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.duration));
  const auto holdBound =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.maxHold));
  auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  auto micros = [](Clock::duration d) {
    return std::chrono::duration<double, std::micro>(d).count();
  };

  RealtimeReport rep;
  rep.scheduling.asked = withDefaultCpus(o.scheduling);
  TripleBuffer<Tube> buffer(prototype);
  std::vector<double> jitter, latency;
  jitter.reserve(static_cast<std::size_t>(length / fine) + 2);
  latency.reserve(static_cast<std::size_t>(length / slow) + 2);

  // Each thread counts in its own locals and writes them out once at its end (no false
  // sharing of counters on the fast path); the join orders those writes before the report.
  struct MpcCounts {
    int updates = 0, published = 0, rejected = 0, overruns = 0, misses = 0, guardRejects = 0;
    long pageFaults = 0;
  } mpcOut;
  struct FastCounts {
    int steps = 0, overruns = 0, holdFaults = 0;
    double periodSumUs = 0, longestHoldUs = 0;
    long pageFaults = 0;
  } fastOut;
  const auto bound =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.latencyBound));
  std::exception_ptr highError, lowError;
  std::atomic<bool> failed{false};
  // Both threads set their scheduling, then wait for the common start t0, which the calling
  // thread sets after locking memory (so that their stacks are locked too, and a refused lock
  // of future pages cannot make a thread's creation fail).
  std::latch ready(2), go(1);
  Clock::time_point t0{}, tEnd{};

  {
    // The MPC thread sleeps between samples; the condition variable only lets a stop request
    // (end of run, or the fast loop threw) cut the sleep short. The fast loop never touches it.
    std::mutex m;
    std::condition_variable_any cv;
    std::jthread mpc([&](std::stop_token stop) {
      rep.scheduling.mpc = applyToThisThread(rep.scheduling.asked.mpc);
      ready.count_down();
      go.wait();
      MpcCounts c;
      const long faults0 = threadPageFaults();
      try {
        for (long k = 0;; ++k) {
          if (t0 + k * slow >= tEnd || failed.load(std::memory_order_relaxed)) break;
          {
            std::unique_lock lock(m);
            cv.wait_until(lock, stop, t0 + k * slow, [] { return false; });
          }
          if (stop.stop_requested()) break;
          const Clock::time_point start = Clock::now();
          if (start - (t0 + k * slow) > slow) {  // skip the samples we missed
            ++c.overruns;
            k = (start - t0) / slow;
          }
          bool pub = high(seconds(start - t0), buffer.back());
          const Clock::time_point done = Clock::now();
          if (latency.size() < latency.capacity()) latency.push_back(micros(done - start));
          ++c.updates;
          if (!pub) ++c.rejected;
          if (pub && o.latencyBound > 0) {
            const Clock::time_point handAt = start + bound;
            if (done > handAt) {
              pub = false;
              ++c.misses;
            } else {
              std::unique_lock lock(m);
              cv.wait_until(lock, stop, handAt, [] { return false; });
              if (stop.stop_requested()) break;
              pub = guard(seconds(Clock::now() - t0), std::as_const(buffer.back()));
              if (!pub) ++c.guardRejects;
            }
          }
          if (pub) {
            buffer.publish();
            ++c.published;
          }
        }
      } catch (...) {
        highError = std::current_exception();
        failed.store(true, std::memory_order_relaxed);
      }
      c.pageFaults = threadPageFaults() - faults0;
      mpcOut = c;
    });

    // A thread that cannot be created ends the run: the MPC thread is released with an empty
    // run (tEnd = t0) and joined, so nothing waits forever.
    auto fastBody = [&] {
      rep.scheduling.fast = applyToThisThread(rep.scheduling.asked.fast);
      const bool sleeps = rep.scheduling.fast.policy == "fifo";
      ready.count_down();
      go.wait();
      FastCounts c;
      const long faults0 = threadPageFaults();
      try {
        Clock::time_point prevStart{};
        for (long k = 0;; ++k) {
          const Clock::time_point deadline = t0 + k * fine;
          if (deadline >= tEnd || failed.load(std::memory_order_relaxed)) break;
          Clock::time_point now = Clock::now();
          if (sleeps && now < deadline) {
            sleepUntilMonotonicNs(
                std::chrono::duration_cast<std::chrono::nanoseconds>(deadline.time_since_epoch())
                    .count());
            now = Clock::now();
          }
          while (now < deadline) {
            detail::cpuRelax();
            now = Clock::now();
          }
          if (now - deadline > fine) {  // skip the steps we missed
            ++c.overruns;
            k = (now - t0) / fine;
          }
          if (c.steps > 0) {
            const Clock::duration held = now - prevStart;
            const double p = micros(held);
            c.periodSumUs += p;
            c.longestHoldUs = std::max(c.longestHoldUs, p);
            if (o.maxHold > 0 && held > holdBound) ++c.holdFaults;
            if (jitter.size() < jitter.capacity())
              jitter.push_back(std::abs(p - o.finePeriod * 1e6));
          }
          prevStart = now;
          const bool fresh = buffer.update();
          low(seconds(now - t0), static_cast<const TripleBuffer<Tube>&>(buffer).front(), fresh);
          ++c.steps;
        }
      } catch (...) {
        lowError = std::current_exception();
        failed.store(true, std::memory_order_relaxed);
      }
      c.pageFaults = threadPageFaults() - faults0;
      fastOut = c;
      mpc.request_stop();  // ends the MPC thread's sleep at once
    };
    std::jthread fast;
    try {
      fast = std::jthread(fastBody);
    } catch (...) {
      go.count_down();
      throw;
    }

    ready.wait();
    if (o.scheduling.lockMemory) {
      rep.scheduling.memoryRefused = lockProcessMemory();
      rep.scheduling.memoryLocked = rep.scheduling.memoryRefused.empty();
    }
    // A common start a little in the future, so that the release does not make the first
    // steps late.
    t0 = Clock::now() + std::chrono::milliseconds(2);
    tEnd = t0 + length;
    go.count_down();
    fast.join();
  }  // joins the MPC thread
  if (rep.scheduling.memoryLocked) unlockProcessMemory();
  if (lowError) std::rethrow_exception(lowError);
  if (highError) std::rethrow_exception(highError);

  rep.fastSteps = fastOut.steps;
  rep.overruns = fastOut.overruns;
  rep.holdFaults = fastOut.holdFaults;
  rep.longestHoldUs = fastOut.longestHoldUs;
  rep.fastPageFaults = fastOut.pageFaults;
  rep.mpcPageFaults = mpcOut.pageFaults;
  rep.mpcUpdates = mpcOut.updates;
  rep.published = mpcOut.published;
  rep.rejected = mpcOut.rejected;
  rep.mpcOverruns = mpcOut.overruns;
  rep.deadlineMisses = mpcOut.misses;
  rep.handoverRejects = mpcOut.guardRejects;
  rep.fastRateHz = fastOut.steps > 1 && fastOut.periodSumUs > 0
                       ? 1e6 * (fastOut.steps - 1) / fastOut.periodSumUs
                       : 0;
  rep.periodJitterUs = percentiles(std::move(jitter));
  rep.mpcLatencyUs = percentiles(std::move(latency));
  return rep;
}

}  // namespace tubempc
