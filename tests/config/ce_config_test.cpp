// The certainty-equivalent controller's own keys: ce.soft_weight (0 or inf: hard) and
// ce.terminal_lqr, parsed, range-checked, written back and turned into OCP settings.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/model_registry.hpp"

using namespace tubempc;

namespace {

ScenarioConfig defaults() { return findModel(kDefaultModel).defaults(); }
std::string error(const std::string& toml) {
  try {
    parseScenario(toml, "t");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(CeConfig, SoftWeightParsesAndRejectsNegativeAndNan) {
  EXPECT_EQ(parseScenario("[ce]\nsoft_weight = 25\n", "t").ce.softWeight, 25.0);
  EXPECT_EQ(parseScenario("[ce]\nsoft_weight = 0.0\n", "t").ce.softWeight, 0.0);
  EXPECT_TRUE(std::isinf(parseScenario("[ce]\nsoft_weight = inf\n", "t").ce.softWeight));
  EXPECT_NE(error("[ce]\nsoft_weight = -1.0\n").find("t: ce.soft_weight: must be >= 0"),
            std::string::npos)
      << error("[ce]\nsoft_weight = -1.0\n");
  EXPECT_NE(error("[ce]\nsoft_weight = nan\n").find("ce.soft_weight"), std::string::npos);
  EXPECT_NE(error("[ce]\nsoft_weight = \"hard\"\n").find("ce.soft_weight: expected a number"),
            std::string::npos);
  EXPECT_NE(error("[ce]\nterminal_lqr = 1\n").find("ce.terminal_lqr: expected a boolean"),
            std::string::npos);
}

TEST(CeConfig, InfiniteWeightRoundTripsThroughToToml) {
  ScenarioConfig c = defaults();
  c.ce.softWeight = INFINITY;
  c.ce.terminalLqr = true;
  const std::string text = toToml(c);
  EXPECT_NE(text.find("soft_weight = inf\n"), std::string::npos) << text;
  const ScenarioConfig r = parseScenario(text, "echo");
  EXPECT_TRUE(std::isinf(r.ce.softWeight));
  EXPECT_TRUE(r.ce.terminalLqr);
}

TEST(CeConfig, ControllerSettingsCarryTheWeightAndTheTerminalCostTheStartGuessDoesNot) {
  ScenarioConfig c = defaultScenario();
  c.ce.softWeight = 42.0;
  c.ce.terminalLqr = true;
  const Quadrotor m(quadrotorParams(c.model));
  const CeOcpSettings ctrl = ceControllerSettings(c, m);
  EXPECT_EQ(ctrl.softWeight, 42.0);
  ASSERT_EQ(ctrl.PT.rows(), 10);
  EXPECT_GT(ctrl.PT.diagonal().minCoeff(), 0.0);
  // Tube MPC's start guess: hard constraints (nu controls per interval), no terminal cost.
  const CeOcpSettings start = ceSettings(c, m);
  EXPECT_EQ(start.softWeight, 0.0);
  EXPECT_EQ(start.PT.size(), 0);
  EXPECT_EQ(CeOcp<Quadrotor>(m, start).dims().nu, 3);
  EXPECT_EQ(CeOcp<Quadrotor>(m, ctrl).dims().nu, 4);
}
