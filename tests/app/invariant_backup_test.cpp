// The fault injection keys sim.freeze_from / sim.freeze_for through `tubempc run`, as a user
// would try a stalled high level (docs/handover.md): every run stops publishing at the given
// instant, the plant runs on its last tube and backup, and what follows is counted. With
// tube.terminal_set a tube whose horizon ends inside the invariant set would carry the set's
// law instead (docs/invariant.md, "The invariant set as the backup"); on the pendulum's
// scenario none does (the set is far smaller than the tubes), which the counts show too.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;
using tubempc::testing::runApp;

nlohmann::json stalledRun(const std::string& name, const std::string& toml) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("tubempc_stall_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path cfg = dir / "stall.toml";
  std::ofstream(cfg) << toml;
  const fs::path out = dir / "out";
  const auto r = runApp("run " + cfg.string() + " --runs 2 --controller tube --out " +
                        out.string() + " -q --no-figures");
  EXPECT_EQ(r.status, 0) << r.out;
  std::ifstream f(out / "summary.json");
  EXPECT_TRUE(f.good()) << r.out;
  return f.good() ? nlohmann::json::parse(f).at("tube") : nlohmann::json{};
}

}  // namespace

TEST(FaultInjection, AStalledHighLevelRunsOnItsLastTubeAndThenIsCountedAsExpired) {
  // The pendulum stops publishing at 1 s for good: its last tube (1 s horizon, no tail) holds
  // the plant until about 2 s, under adversarial disturbances; the remaining 2 s are expired.
  const auto t =
      stalledRun("pendulum",
                 "[model]\nname = \"pendulum\"\n[sim]\nduration = 4.0\n"
                 "freeze_from = 1.0\nfreeze_for = 100.0\ndisturbance = \"adversarial\"\n");
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(t.at("tube_exits"), 0) << t.dump();
  EXPECT_EQ(t.at("violating_runs"), 0);
  EXPECT_EQ(t.at("tubes_ending_in_terminal_set"), 0);
  EXPECT_EQ(t.at("terminal_set_steps"), 0);
  const double fine = 1e-4;
  EXPECT_GT(t.at("expired_steps").get<double>(), 2 * 1.8 / fine) << t.dump();
  EXPECT_LT(t.at("expired_steps").get<double>(), 2 * 2.1 / fine) << t.dump();
  // Without the stall nothing expires: the count is the stall's.
  const auto free = stalledRun("pendulum_free",
                               "[model]\nname = \"pendulum\"\n[sim]\nduration = 4.0\n"
                               "disturbance = \"adversarial\"\n");
  ASSERT_FALSE(free.empty());
  EXPECT_EQ(free.at("expired_steps"), 0);
}
