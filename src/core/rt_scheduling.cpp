// Real-time scheduling requests (core/rt_scheduling.hpp): POSIX calls whose refusals become
// reports, never errors.
#include "tubempc/core/rt_scheduling.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#endif

namespace tubempc {

namespace {

std::string why(const char* what, int err) { return std::string(what) + ": " + std::strerror(err); }

void append(std::string& to, const std::string& s) {
  if (s.empty()) return;
  if (!to.empty()) to += "; ";
  to += s;
}

}  // namespace

#if defined(__linux__)

SchedulingRequest withDefaultCpus(SchedulingRequest r) {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return r;
  int first = -1, last = -1;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) {
      if (first < 0) first = c;
      last = c;
    }
  if (last < 0) return r;
  if (r.fast.cpu < 0) r.fast.cpu = last;
  // With one core the MPC thread shares it, unpinned: its priority alone orders the two.
  if (r.mpc.cpu < 0 && first != r.fast.cpu) r.mpc.cpu = first;
  return r;
}

ThreadGrant applyToThisThread(const ThreadRequest& r) {
  ThreadGrant g;
  const pthread_t self = pthread_self();
  if (r.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (r.cpu < CPU_SETSIZE) CPU_SET(r.cpu, &set);
    const int err = r.cpu < CPU_SETSIZE ? pthread_setaffinity_np(self, sizeof set, &set) : EINVAL;
    if (err == 0)
      g.cpu = r.cpu;
    else
      append(g.refused, why(("core " + std::to_string(r.cpu)).c_str(), err));
  }
  if (r.realtime) {
    sched_param p{};
    p.sched_priority = r.priority;
    const int err = pthread_setschedparam(self, SCHED_FIFO, &p);
    if (err != 0) append(g.refused, why("SCHED_FIFO", err));
  }
  int policy = SCHED_OTHER;
  sched_param p{};
  if (pthread_getschedparam(self, &policy, &p) == 0 && policy == SCHED_FIFO) {
    g.policy = "fifo";
    g.priority = p.sched_priority;
  }
  return g;
}

std::string lockProcessMemory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return "";
  const int first = errno;
  // An unprivileged process is held to RLIMIT_MEMLOCK; raise the soft limit to the hard one
  // (allowed without privilege) and try once more.
  rlimit lim{};
  if (getrlimit(RLIMIT_MEMLOCK, &lim) == 0 && lim.rlim_cur != lim.rlim_max) {
    lim.rlim_cur = lim.rlim_max;
    if (setrlimit(RLIMIT_MEMLOCK, &lim) == 0 && mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return "";
  }
  return why("mlockall", first);
}

void unlockProcessMemory() { munlockall(); }

long threadPageFaults() {
  rusage u{};
  if (getrusage(RUSAGE_THREAD, &u) != 0) return 0;
  return u.ru_minflt + u.ru_majflt;
}

void sleepUntilMonotonicNs(long long ns) {
  timespec t{};
  t.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  t.tv_nsec = static_cast<long>(ns % 1000000000LL);
  // EINTR (a signal) just ends the sleep early; the caller's clock check decides what's next.
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr);
}

#else

SchedulingRequest withDefaultCpus(SchedulingRequest r) { return r; }

ThreadGrant applyToThisThread(const ThreadRequest& r) {
  ThreadGrant g;
  if (r.realtime || r.cpu >= 0) g.refused = "real-time scheduling is implemented for Linux only";
  return g;
}

std::string lockProcessMemory() { return "mlockall: implemented for Linux only"; }
void unlockProcessMemory() {}
long threadPageFaults() { return 0; }
void sleepUntilMonotonicNs(long long) {}

#endif

}  // namespace tubempc
