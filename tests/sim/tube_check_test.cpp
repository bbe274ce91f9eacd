#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/lqr_tube_check.hpp"

using namespace tubempc;

using tubempc::testing::runApp;

namespace {
// The check of the default scenario's model (the quadrotor, Lemma 1's trace form).
TubeCheckReport defaultTubeCheck(const LqrTubeCheck& s) {
  const ScenarioConfig c = defaultScenario();
  return scenarioTubeCheck(c, s);
}
}  // namespace

TEST(TubeCheck, DefaultBounderTubeHoldsFor201Runs) {
  LqrTubeCheck s;
  s.check.runs = 201;
  s.check.jobs = 2;
  const TubeCheckReport rep = defaultTubeCheck(s);
  ASSERT_EQ(rep.status, HeuristicStatus::Ok);
  const auto& r = rep.result;
  ASSERT_TRUE(r.ok);
  EXPECT_LE(r.maxTubeRatio, 1.0 + 1e-6);
  EXPECT_EQ(r.inputBoundViolations, 0);
  EXPECT_EQ(r.fineGridViolations7, 0);
  EXPECT_EQ(r.fineGridIndefinite, 0);
  // The check has teeth: adversarial disturbances drive the state to the tube boundary.
  EXPECT_GT(r.maxRatio[2], 0.99);
  EXPECT_GT(r.maxRatioAfterStart, 0.99);
  ASSERT_EQ(r.tubeRadiusEnd.size(), 10u);
  EXPECT_GT(r.tubeRadiusEnd[0], 0.0);
}

TEST(TubeCheck, DisturbancesBeyondTheDesignSetBreakTheTube) {
  // Negative control: the check must be able to fail. Simulating with a disturbance set
  // twice the size of W (the tube was designed for W) drives trajectories out.
  LqrTubeCheck s;
  s.check.runs = 30;
  s.check.disturbanceScale = 2.0;
  const TubeCheckReport rep = defaultTubeCheck(s);
  ASSERT_EQ(rep.status, HeuristicStatus::Ok);
  EXPECT_GT(rep.result.maxTubeRatio, 1.1);
}

TEST(TubeCheck, CommandPrintsTheDocumentedJson) {
  const auto c = runApp("tube-check --runs 9 --seed 3 --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  EXPECT_EQ(j.at("runs"), 9);
  EXPECT_EQ(j.at("seed"), 3);
  EXPECT_EQ(j.at("bounder"), "trace");
  EXPECT_LE(j.at("max_tube_ratio").get<double>(), 1.0 + 1e-6);
  EXPECT_EQ(j.at("input_bound_violations"), 0);
  EXPECT_EQ(j.at("tube_radius_end").size(), 10u);
}

TEST(TubeCheck, BadCommandLineInputExitsWithStatus2) {
  for (const char* args : {"tube-check --runs 0", "tube-check --runs -3", "tube-check --runs abc",
                           "tube-check --bogus", "tube-check --bounder box", "",
                           "tube-check --fine-step 1", "no-such-command"}) {
    const auto c = runApp(args);
    EXPECT_EQ(c.status, 2) << args << ": " << c.out;
    EXPECT_FALSE(c.out.empty()) << args;
  }
}
