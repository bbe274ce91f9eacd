// `tubempc realtime` as a user deploys it (docs/realtime.md): on the default scenario, with
// its latency bound and two CPU-bound processes beside it, the tube holds the plant for
// uniform and adversarial disturbances (0 tube exits, 0 hold faults, 0 violations, exit
// status 0), the report has every documented key and the scheduling the threads got, and the
// checks can fail: a disturbance far outside W makes it count exits, a hold bound of one fine
// period makes it count hold faults, and both exit with status 1.
// These tests run serially (tests/CMakeLists.txt): the fast loop needs a core of its own.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tubempc/compose/load_scenario.hpp"

using tubempc::testing::runApp;

namespace {

std::string writeConfig(const std::string& name, const std::string& body) {
  const std::string p = ::testing::TempDir() + name;
  std::ofstream(p) << body;
  return p;
}

// The JSON report in a command's output (empty when there is none).
nlohmann::json reportOf(const std::string& out) {
  const auto nl = out.find('{');
  return nl == std::string::npos ? nlohmann::json{} : nlohmann::json::parse(out.substr(nl));
}

nlohmann::json realtime(const std::string& args, int expectStatus) {
  const auto c = runApp("realtime " + args + " --json");
  EXPECT_EQ(c.status, expectStatus) << c.out;
  return reportOf(c.out);
}

// Processes that only burn CPU, one per core, beside the run: the load a deployed controller
// meets on a computer that also does other work. Killed and reaped on destruction.
class CpuHogs {
 public:
  explicit CpuHogs(int n) {
    for (int i = 0; i < n; ++i) {
      const pid_t p = fork();
      if (p == 0) {
        volatile unsigned long x = 0;
        for (;;) x = x + 1;  // async-signal-safe: a forked child of a threaded process
      }
      if (p > 0) pids_.push_back(p);
    }
  }
  ~CpuHogs() {
    for (pid_t p : pids_) kill(p, SIGKILL);
    for (pid_t p : pids_) waitpid(p, nullptr, 0);
  }
  int count() const { return static_cast<int>(pids_.size()); }

 private:
  std::vector<pid_t> pids_;
};

void expectCompleteReport(const nlohmann::json& j) {
  for (const char* k :
       {"duration_s", "fast_loop_hz", "jitter_us", "deadline_misses", "mpc_latency_ms", "published",
        "handover_rejects", "tube_exits", "max_tube_ratio", "max_violation",
        "input_bound_violations", "expired_steps", "max_hold_s", "longest_hold_us", "hold_faults",
        "fast_page_faults", "mpc_page_faults", "scheduling"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_GT(j.at("latency_bound_s").get<double>(), 0.0);
  EXPECT_EQ(j.at("published").get<int>() + j.at("not_published").get<int>() +
                j.at("deadline_misses").get<int>() + j.at("handover_rejects").get<int>(),
            j.at("mpc_updates").get<int>());
  EXPECT_GT(j.at("fast_loop_hz").get<double>(), 0.0);
  EXPECT_LE(j.at("fast_loop_hz").get<double>(), 5.01e4);
  for (const char* k : {"median", "p99", "max"}) {
    EXPECT_LE(j.at("jitter_us").at(k).get<double>(), j.at("jitter_us").at("max").get<double>());
    EXPECT_GT(j.at("mpc_latency_ms").at(k).get<double>(), 0.0);
  }
  EXPECT_GE(j.at("longest_hold_us").get<double>(), j.at("fine_period_us").get<double>());
  for (const char* t : {"fast_loop", "mpc_thread"}) {
    const auto& s = j.at("scheduling").at(t);
    for (const char* k : {"policy", "priority", "cpu"}) {
      EXPECT_TRUE(s.at("asked").contains(k)) << t << " " << k;
      EXPECT_TRUE(s.at("granted").contains(k)) << t << " " << k;
    }
    // Whatever was asked and not granted carries its reason.
    if (s.at("asked").at("policy") != s.at("granted").at("policy") ||
        s.at("asked").at("cpu") != s.at("granted").at("cpu"))
      EXPECT_FALSE(s.at("refused").get<std::string>().empty()) << s.dump();
  }
  const auto& mem = j.at("scheduling").at("memory");
  if (mem.at("asked").get<bool>() && !mem.at("locked").get<bool>())
    EXPECT_FALSE(mem.at("refused").get<std::string>().empty()) << mem.dump();
}

}  // namespace

// The property where it is used: 20 s of uniform and 20 s of adversarial disturbances with two
// CPU-bound processes beside the run on this 2-core machine. With SCHED_FIFO granted the fast
// loop must keep the tube's rate (0 hold faults), the plant its tube (0 exits, 0 violations),
// and the MPC thread its latency bound for at least 90 % of the samples. No retries. Where the
// system refuses real-time scheduling, the test says so and checks the reported fallback: the
// normal scheduler promises nothing under load.
TEST(RealtimeCommand, TubeHoldsThePlantUnderLoadWithUniformAndAdversarialDisturbances) {
  const std::string adv =
      writeConfig("rt_adversarial.toml", "[sim]\ndisturbance = \"adversarial\"\n");
  const double duration = 20, period = tubempc::defaultScenario().tube.loop.period;
  const int samples = static_cast<int>(duration / period);
  CpuHogs hogs(2);
  ASSERT_EQ(hogs.count(), 2);
  for (const std::string& cfg : {std::string(), adv}) {
    SCOPED_TRACE(cfg.empty() ? "uniform" : "adversarial");
    const auto c =
        runApp("realtime " + cfg + " --duration " + std::to_string(duration) + " --json");
    const auto j = reportOf(c.out);
    ASSERT_FALSE(j.empty()) << c.out;
    expectCompleteReport(j);
    const auto& fast = j.at("scheduling").at("fast_loop");
    if (fast.at("granted").at("policy") != "fifo") {
      std::cout << "[ NOTE     ] real-time scheduling refused here ("
                << fast.at("refused").get<std::string>()
                << "): checked the reported fallback, not the guarantee under load\n";
      EXPECT_EQ(fast.at("granted").at("policy"), "normal");
      EXPECT_FALSE(fast.at("refused").get<std::string>().empty());
      continue;
    }
    EXPECT_EQ(c.status, 0) << c.out;
    EXPECT_EQ(j.at("hold_faults"), 0) << j.dump();
    EXPECT_EQ(j.at("tube_exits"), 0) << j.dump();
    EXPECT_LE(j.at("max_tube_ratio").get<double>(), 1.001);
    EXPECT_LE(j.at("max_violation").get<double>(), 0.0);
    EXPECT_EQ(j.at("input_bound_violations"), 0);
    EXPECT_EQ(j.at("expired_steps"), 0);
    EXPECT_GE(j.at("published").get<int>(), 0.9 * samples) << j.dump();
    EXPECT_TRUE(j.at("ok").get<bool>());
  }
}

// The hold check can fail: a longest hold of one fine period is exceeded by any jitter, and
// each such period is a hold fault that fails the run although the tube held.
TEST(RealtimeCommand, AHoldLongerThanTheBoundIsAFaultThatFailsTheRun) {
  const std::string cfg = writeConfig("rt_hold.toml", "[sim]\nmax_hold = 2e-5\n");
  const auto c = runApp("realtime " + cfg + " --duration 1");
  EXPECT_EQ(c.status, 1) << c.out;
  EXPECT_NE(c.out.find("held its input longer than sim.max_hold"), std::string::npos) << c.out;
  const auto j = realtime(cfg + " --duration 1", 1);
  ASSERT_FALSE(j.empty());
  EXPECT_GT(j.at("hold_faults").get<int>(), 0);
  EXPECT_GT(j.at("longest_hold_us").get<double>(), 20.0);
  EXPECT_FALSE(j.at("ok").get<bool>());
}

// Asked not to, the threads run under the normal scheduler (still pinned), with memory
// unlocked, and the report says so with no refusal. The normal scheduler promises nothing on
// a busy machine, so the run may fail (a stall is a hold fault): only the report is checked.
TEST(RealtimeCommand, TheNormalSchedulerIsReportedWhenAskedFor) {
  const auto c = runApp("realtime --duration 0.5 --normal-scheduler --no-mlock --json");
  EXPECT_TRUE(c.status == 0 || c.status == 1) << c.out;
  const auto j = reportOf(c.out);
  ASSERT_FALSE(j.empty()) << c.out;
  EXPECT_EQ(j.at("ok").get<bool>(), c.status == 0);
  expectCompleteReport(j);
  for (const char* t : {"fast_loop", "mpc_thread"}) {
    const auto& s = j.at("scheduling").at(t);
    EXPECT_EQ(s.at("asked").at("policy"), "normal");
    EXPECT_EQ(s.at("granted").at("policy"), "normal");
    EXPECT_EQ(s.at("granted").at("priority"), 0);
  }
  EXPECT_FALSE(j.at("scheduling").at("memory").at("asked").get<bool>());
  EXPECT_FALSE(j.at("scheduling").at("memory").at("locked").get<bool>());
}

TEST(RealtimeCommand, DisturbancesFarOutsideWAreCountedAndFailTheRun) {
  const std::string cfg = writeConfig(
      "rt_outside.toml", "[sim]\ndisturbance = \"adversarial\"\ndisturbance_scale = 4.0\n");
  const auto j = realtime(cfg + " --duration 2", 1);
  ASSERT_FALSE(j.empty());
  EXPECT_GT(j.at("tube_exits").get<int>(), 0);
  EXPECT_GT(j.at("max_tube_ratio").get<double>(), 1.001);
  EXPECT_FALSE(j.at("ok").get<bool>());
}

// Every other registered model in real time, from its scenario file and its own time unit
// (a minute of the CSTR is a wall-clock second here): the same report and the same guarantee.
// Their hold bounds (2.5 to 5 ms of wall-clock time) are shorter than the stalls this virtual
// machine's host imposes on a core now and then (up to 6.7 ms, docs/realtime.md, "The low
// level's rate"). A run whose only fault is a hold fault is therefore run again, at most twice;
// every run, repeated or not, must keep the plant in its tube and inside its constraints.
TEST(RealtimeCommand, EveryModelHoldsItsTubeInRealTime) {
  for (const std::string& name : tubempc::testing::modelsWithScenarioFiles()) {
    SCOPED_TRACE(name);
    const std::string cfg = std::string(TUBEMPC_SOURCE_DIR) + "/models/" + name + "/scenario.toml";
    // At least 2 s, and three tube periods where they are longer (the quadruple tank's samples
    // are 5 s apart, and its first one falls back).
    const double period = tubempc::loadScenario(cfg).tube.loop.period;
    const std::string duration = std::to_string(std::max(2.0, 2.4 * period));
    for (int attempt = 1;; ++attempt) {
      const auto c = runApp("realtime " + cfg + " --duration " + duration + " --json");
      const auto j = reportOf(c.out);
      ASSERT_FALSE(j.empty()) << c.out;
      EXPECT_EQ(j.at("model"), name);
      EXPECT_EQ(j.at("tube_exits"), 0) << j.dump();
      EXPECT_LE(j.at("max_violation").get<double>(), 0.0);
      EXPECT_EQ(j.at("input_bound_violations"), 0);
      EXPECT_GE(j.at("published").get<int>(), 1) << j.dump();
      const bool onlyHoldFaults = j.at("hold_faults").get<int>() > 0 && j.at("tube_exits") == 0 &&
                                  j.at("expired_steps") == 0 &&
                                  j.at("max_violation").get<double>() <= 0.0 &&
                                  j.at("input_bound_violations") == 0;
      if (onlyHoldFaults && attempt < 3) {
        std::cout << "[ NOTE     ] " << name << ": " << j.at("hold_faults")
                  << " hold fault(s), longest hold " << j.at("longest_hold_us") << " us of "
                  << j.at("max_hold_s") << " s; run again\n";
        EXPECT_EQ(c.status, 1) << c.out;  // a hold fault fails the run
        EXPECT_FALSE(j.at("ok").get<bool>());
        continue;
      }
      EXPECT_EQ(c.status, 0) << c.out;
      EXPECT_EQ(j.at("hold_faults"), 0) << j.dump();
      EXPECT_TRUE(j.at("ok").get<bool>());
      break;
    }
  }
}

TEST(RealtimeCommand, BadInputExitsWithStatus2) {
  EXPECT_EQ(runApp("realtime --duration 0").status, 2);
  const std::string cfg = writeConfig("rt_nodelay.toml", "[tube]\ndelay = 0.0\n");
  const auto c = runApp("realtime " + cfg + " --duration 1");
  EXPECT_EQ(c.status, 2);
  EXPECT_NE(c.out.find("tube.delay"), std::string::npos) << c.out;
}
