// summary.json's settings block comes from the key table: exactly the keys marked `summary`,
// nested by table, each with the value the scenario read (choices by name, infinities as
// "inf"), so that adding a key to the report is one line in its definition.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/scenario/config_keys.hpp"
#include "tubempc/scenario/key_table.hpp"

namespace tubempc {
namespace {

// The dotted paths of every leaf of a JSON object ("tube.braking.enabled").
void leaves(const nlohmann::json& j, const std::string& prefix, std::vector<std::string>& out) {
  for (const auto& [k, v] : j.items()) {
    const std::string path = prefix.empty() ? k : prefix + "." + k;
    if (v.is_object())
      leaves(v, path, out);
    else
      out.push_back(path);
  }
}

TEST(SummarySettings, AreTheMarkedKeysWithTheValuesTheScenarioRead) {
  const ScenarioConfig c = parseScenario(R"(
[ce]
N = 4
soft_weight = inf
[tube]
mode = "zero_order"
delay = 0.04
[tube.braking]
enabled = false
[sim]
disturbance = "adversarial"
disturbance_scale = 0.5
)",
                                         "test");
  const nlohmann::json s = summarySettings(c);
  EXPECT_EQ(s.at("ce").at("N"), 4);
  EXPECT_EQ(s.at("ce").at("soft_weight"), "inf");
  EXPECT_EQ(s.at("tube").at("mode"), "zero_order");
  EXPECT_EQ(s.at("tube").at("delay").get<double>(), 0.04);
  EXPECT_EQ(s.at("tube").at("braking").at("enabled"), false);
  EXPECT_EQ(s.at("sim").at("disturbance"), "adversarial");
  EXPECT_EQ(s.at("sim").at("disturbance_scale").get<double>(), 0.5);
  EXPECT_EQ(s.at("tube").at("bounder"), c.tube.bounder);

  std::vector<std::string> written, marked;
  leaves(s, "", written);
  for (const keys::Table& t : keys::definitions(c.model.name))
    for (const keys::Key& k : t.keys)
      if (k.summary) marked.push_back(std::string(t.name) + "." + std::string(k.name));
  std::sort(written.begin(), written.end());
  std::sort(marked.begin(), marked.end());
  EXPECT_GE(marked.size(), 20u);
  EXPECT_EQ(written, marked);
}

// A finite soft weight is a number, the report's cue for soft constraints.
TEST(SummarySettings, AFiniteSoftWeightIsANumber) {
  const ScenarioConfig c = parseScenario("[ce]\nsoft_weight = 100.0\n", "test");
  EXPECT_EQ(summarySettings(c).at("ce").at("soft_weight").get<double>(), 100.0);
}

}  // namespace
}  // namespace tubempc
