// `tubempc realtime` as a user deploys it (docs/realtime.md): on the default scenario, with
// its latency bound, the tube holds the plant for uniform and adversarial disturbances (0
// tube exits, 0 violations, exit status 0), the report has every documented key, and the
// checks can fail: a disturbance far outside W makes it count exits and exit with status 1.
// These tests run serially (tests/CMakeLists.txt): the fast loop needs a core of its own.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"
#include "tubempc/config/load_scenario.hpp"

using tubempc::testing::runApp;

namespace {

std::string writeConfig(const std::string& name, const std::string& body) {
  const std::string p = ::testing::TempDir() + name;
  std::ofstream(p) << body;
  return p;
}

nlohmann::json realtime(const std::string& args, int expectStatus) {
  const auto c = runApp("realtime " + args + " --json");
  EXPECT_EQ(c.status, expectStatus) << c.out;
  const auto nl = c.out.find('{');
  return nl == std::string::npos ? nlohmann::json{} : nlohmann::json::parse(c.out.substr(nl));
}

}  // namespace

TEST(RealtimeCommand, TubeHoldsThePlantUnderUniformAndAdversarialDisturbances) {
  const std::string adv =
      writeConfig("rt_adversarial.toml", "[sim]\ndisturbance = \"adversarial\"\n");
  for (const std::string& cfg : {std::string(), adv}) {
    const auto j = realtime(cfg + " --duration 3", 0);
    ASSERT_FALSE(j.empty());
    for (const char* k :
         {"duration_s", "fast_loop_hz", "jitter_us", "deadline_misses", "mpc_latency_ms",
          "published", "handover_rejects", "tube_exits", "max_tube_ratio", "max_violation",
          "input_bound_violations", "expired_steps"})
      EXPECT_TRUE(j.contains(k)) << k;
    EXPECT_GT(j.at("latency_bound_s").get<double>(), 0.0);
    EXPECT_EQ(j.at("tube_exits"), 0) << j.dump();
    EXPECT_LE(j.at("max_tube_ratio").get<double>(), 1.001);
    EXPECT_LE(j.at("max_violation").get<double>(), 0.0);
    EXPECT_EQ(j.at("input_bound_violations"), 0);
    EXPECT_EQ(j.at("expired_steps"), 0);
    EXPECT_GE(j.at("published").get<int>(), 1) << j.dump();
    EXPECT_EQ(j.at("published").get<int>() + j.at("not_published").get<int>() +
                  j.at("deadline_misses").get<int>() + j.at("handover_rejects").get<int>(),
              j.at("mpc_updates").get<int>());
    EXPECT_GT(j.at("fast_loop_hz").get<double>(), 0.0);
    EXPECT_LE(j.at("fast_loop_hz").get<double>(), 5.01e4);
    for (const char* k : {"median", "p99", "max"}) {
      EXPECT_LE(j.at("jitter_us").at(k).get<double>(), j.at("jitter_us").at("max").get<double>());
      EXPECT_GT(j.at("mpc_latency_ms").at(k).get<double>(), 0.0);
    }
    EXPECT_TRUE(j.at("ok").get<bool>());
  }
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
TEST(RealtimeCommand, EveryModelHoldsItsTubeInRealTime) {
  for (const std::string& name : tubempc::testing::modelsWithScenarioFiles()) {
    SCOPED_TRACE(name);
    const std::string cfg = std::string(TUBEMPC_SOURCE_DIR) + "/models/" + name + "/scenario.toml";
    // At least 2 s, and three tube periods where they are longer (the quadruple tank's samples
    // are 5 s apart, and its first one falls back).
    const double period = tubempc::loadScenario(cfg).tube.loop.period;
    const std::string duration = std::to_string(std::max(2.0, 2.4 * period));
    const auto j = realtime(cfg + " --duration " + duration, 0);
    ASSERT_FALSE(j.empty());
    EXPECT_EQ(j.at("model"), name);
    EXPECT_EQ(j.at("tube_exits"), 0) << j.dump();
    EXPECT_LE(j.at("max_violation").get<double>(), 0.0);
    EXPECT_EQ(j.at("input_bound_violations"), 0);
    EXPECT_GE(j.at("published").get<int>(), 1) << j.dump();
    EXPECT_TRUE(j.at("ok").get<bool>());
  }
}

TEST(RealtimeCommand, BadInputExitsWithStatus2) {
  EXPECT_EQ(runApp("realtime --duration 0").status, 2);
  const std::string cfg = writeConfig("rt_nodelay.toml", "[tube]\ndelay = 0.0\n");
  const auto c = runApp("realtime " + cfg + " --duration 1");
  EXPECT_EQ(c.status, 2);
  EXPECT_NE(c.out.find("tube.delay"), std::string::npos) << c.out;
}
