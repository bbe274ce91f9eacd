// Real-time scheduling for the threads of the real-time mode (docs/realtime.md, "Scheduling"):
// a policy and priority, a core, and locked memory, each asked of the operating system and
// reported as granted or refused. A refusal is never an error: the thread goes on under the
// normal scheduler and the report says what was asked, what was granted and why not.
// Linux only; elsewhere every request is reported as refused.
#pragma once
#include <string>

namespace tubempc {

/// What one thread asks for.
struct ThreadRequest {
  bool realtime = true;  ///< SCHED_FIFO at `priority`; false: the normal scheduler
  int priority = 80;     ///< SCHED_FIFO priority, 1..99
  int cpu = -1;          ///< the core to pin to; -1: no pinning
};

/// What one thread got.
struct ThreadGrant {
  std::string policy = "normal";  ///< "fifo" or "normal": what the thread runs under
  int priority = 0;               ///< its SCHED_FIFO priority (0 under the normal scheduler)
  int cpu = -1;                   ///< the core it is pinned to, -1: not pinned
  std::string refused;            ///< why a request was refused ("" when all was granted)
};

/// What the two threads of the real-time mode ask for. The defaults suit 2 cores: the fast
/// loop on the last core at the higher priority, the MPC thread on the first below it.
struct SchedulingRequest {
  ThreadRequest fast{true, 80, -1};  ///< cpu -1: chosen by defaultCpus()
  ThreadRequest mpc{true, 70, -1};
  bool lockMemory = true;  ///< mlockall(MCL_CURRENT | MCL_FUTURE) for the run
};

struct SchedulingReport {
  SchedulingRequest asked;  ///< with the cores actually chosen
  ThreadGrant fast, mpc;
  bool memoryLocked = false;
  std::string memoryRefused;  ///< why mlockall failed ("" when locked or not asked)
};

/// Fills the cores left at -1: the fast loop on the last core this process may use, the MPC
/// thread on another one where there are two or more (else on the same, unpinned).
SchedulingRequest withDefaultCpus(SchedulingRequest r);

/// Applies `r` to the calling thread and reports what it got. Never throws.
ThreadGrant applyToThisThread(const ThreadRequest& r);

/// Locks the process's memory (present and future pages); "" on success, else why not.
std::string lockProcessMemory();
void unlockProcessMemory();

/// Minor plus major page faults of the calling thread so far (0 where not available).
long threadPageFaults();

/// Sleeps until the absolute CLOCK_MONOTONIC time `ns` (std::chrono::steady_clock's epoch on
/// Linux); returns at once when it has passed.
void sleepUntilMonotonicNs(long long ns);

}  // namespace tubempc
