// The fault injection keys sim.freeze_from / sim.freeze_for through `tubempc run`, as a user
// would try a stalled high level (docs/handover.md): every run stops publishing at the given
// instant, the plant runs on its last tube and backup, and what follows is counted. Without
// the invariant set the last tube runs out and the rest is expired; with it (the pendulum's
// default, tube.terminal_set = "backup") a tube whose horizon ends inside the set carries the
// set's law after it (docs/invariant.md, "The invariant set as the backup") and nothing expires.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;
using tubempc::testing::runApp;

// The run's tube block; `status` is the exit status expected, `line` receives its output.
nlohmann::json stalledRun(const std::string& name, const std::string& toml, int status = 0,
                          std::string* line = nullptr) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("tubempc_stall_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path cfg = dir / "stall.toml";
  std::ofstream(cfg) << toml;
  const fs::path out = dir / "out";
  const auto r = runApp("run " + cfg.string() + " --runs 2 --controller tube --out " +
                        out.string() + " -q --no-figures");
  EXPECT_EQ(r.status, status) << r.out;
  if (line) *line = r.out;
  std::ifstream f(out / "summary.json");
  EXPECT_TRUE(f.good()) << r.out;
  return f.good() ? nlohmann::json::parse(f).at("tube") : nlohmann::json{};
}

// The pendulum's scenario with the tube.terminal_set given, stalled at 1 s for good when
// `stall`, 4 s under adversarial disturbances.
std::string pendulumToml(const std::string& terminalSet, bool stall) {
  return "[model]\nname = \"pendulum\"\n[tube]\nterminal_set = \"" + terminalSet +
         "\"\n[sim]\nduration = 4.0\ndisturbance = \"adversarial\"\n" +
         (stall ? "freeze_from = 1.0\nfreeze_for = 100.0\n" : "");
}

}  // namespace

TEST(FaultInjection, AStalledHighLevelRunsOnItsLastTubeAndThenIsCountedAsExpired) {
  // The pendulum stops publishing at 1 s for good: its last tube (1 s horizon, no tail) holds
  // the plant until about 2 s, under adversarial disturbances; the remaining 2 s are expired.
  // That is a collapse, and the run says so first (exit status 1), with when it began.
  std::string line;
  const auto t = stalledRun("pendulum", pendulumToml("none", true), 1, &line);
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(line.rfind("tube: COLLAPSED: tubes expired in 2 of 2 runs (first at t = ", 0), 0u)
      << line;
  EXPECT_NE(line.find("no RTI or certification failed: the high level published nothing"),
            std::string::npos)
      << line;
  EXPECT_EQ(t.at("verdict").at("status"), "collapsed");
  const double expiredAt = t.at("events").at("expiry").at("first").at("t");
  EXPECT_GT(expiredAt, 1.9);
  EXPECT_LT(expiredAt, 2.1);
  EXPECT_EQ(t.at("tube_exits"), 0) << t.dump();
  EXPECT_EQ(t.at("violating_runs"), 0);
  EXPECT_EQ(t.at("tubes_ending_in_terminal_set"), 0);
  EXPECT_EQ(t.at("terminal_set_steps"), 0);
  const double fine = 1e-4;
  EXPECT_GT(t.at("expired_steps").get<double>(), 2 * 1.8 / fine) << t.dump();
  EXPECT_LT(t.at("expired_steps").get<double>(), 2 * 2.1 / fine) << t.dump();
  // Without the stall nothing expires: the count is the stall's.
  const auto free = stalledRun("pendulum_free", pendulumToml("none", false), 0, &line);
  ASSERT_FALSE(free.empty());
  EXPECT_EQ(free.at("expired_steps"), 0);
  EXPECT_EQ(free.at("verdict").at("status"), "held");
  EXPECT_EQ(line.rfind("tube: held. ", 0), 0u) << line;
}

TEST(FaultInjection, WithTheInvariantSetAStalledHighLevelLeavesTheSetsLawForever) {
  // The same stall with the pendulum's default invariant backup: the last tube ends inside the
  // set, so the plant runs under the set's law for the remaining 2 s and beyond.
  const auto t = stalledRun("pendulum_set", pendulumToml("backup", true));
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(t.at("tube_exits"), 0) << t.dump();
  EXPECT_EQ(t.at("violating_runs"), 0);
  EXPECT_EQ(t.at("input_bound_violations"), 0);
  EXPECT_EQ(t.at("expired_steps"), 0) << t.dump();
  EXPECT_GT(t.at("tubes_ending_in_terminal_set").get<int>(), 0);
  const double fine = 1e-4;
  EXPECT_GT(t.at("terminal_set_steps").get<double>(), 2 * 1.8 / fine) << t.dump();
}
