// report.md's certainty-equivalent section and rows: the soft state constraints' weight, the
// samples that cut into them and the relaxed QPs, from a synthetic summary; hard constraints are
// named.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tubempc/app/report.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string report(const json& s) {
  const fs::path dir =
      fs::temp_directory_path() / ("tubempc_ce_report_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  tubempc::app::writeReport(s, dir.string());
  std::ifstream f(dir / "report.md");
  std::stringstream ss;
  ss << f.rdbuf();
  fs::remove_all(dir);
  return ss.str();
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

json summary(const json& weight) {
  return {{"scenario", "s"},
          {"model",
           {{"name", "quadrotor"},
            {"time_unit", "s"},
            {"paper_model", true},
            {"states",
             {{{"name", "p_x"}, {"unit", "m"}},
              {{"name", "p_y"}, {"unit", "m"}},
              {{"name", "p_z"}, {"unit", "m"}},
              {{"name", "v_x"}, {"unit", "m/s"}}}},
            {"constraints", {{{"text", "p_x <= 4"}, {"C", {1, 0, 0, 0}}, {"c", 4.0}}}},
            {"weighted_states", {0, 1, 2}},
            {"plot_states", {0, 2}}}},
          {"settings", {{"ce", {{"N", 6}, {"soft_weight", weight}}}}},
          {"ce",
           {{"violating_runs", 50},
            {"samples", 1500},
            {"softened_samples", 600},
            {"relaxed_qps", 0},
            {"max_slack", 0.515},
            {"final_error", {{"median", 0.056}, {"p99", 0.12}, {"max", 0.131}}},
            {"constraint_max", {0.515}},
            {"nominal",
             {{"samples", 30},
              {"softened_samples", 12},
              {"relaxed_qps", 0},
              {"final_error", 0.055},
              {"constraint_max", {0.25}}}}}}};
}

TEST(CeReport, SoftStateConstraintSectionAndRows) {
  const std::string r = report(summary(10.0));
  EXPECT_TRUE(has(r, "\n## The certainty-equivalent baseline\n")) << r;
  EXPECT_TRUE(has(r, "`ce.soft_weight` = 10 per unit of excess and of time (s).")) << r;
  EXPECT_TRUE(has(r,
                  "cuts into a state constraint: 600 of 1500 (nominal run 12 of 30); relaxed QPs: "
                  "0 (nominal 0). Final error in p_x, p_y, p_z: median 0.056 m, max 0.131 m, "
                  "nominal 0.055 m. Closest approach to `p_x <= 4`: -0.515 (nominal run -0.25)."))
      << r;
  EXPECT_TRUE(has(r, "The weight trades excess against tracking")) << r;
  EXPECT_TRUE(has(r, "| samples with an active slack (soft state constraint cut into) | 600 |"))
      << r;
  EXPECT_TRUE(has(r, "| relaxed QPs (infeasible, solved relaxed) | 0 |")) << r;
  EXPECT_TRUE(has(r, "| max slack (constraint units) | 0.515 |")) << r;
  EXPECT_TRUE(has(r, "| closest approach to `p_x <= 4` | -0.515 |")) << r;
  EXPECT_TRUE(has(r, "| final error in p_x, p_y, p_z (m), median / max | 0.056 / 0.131 |")) << r;
  EXPECT_FALSE(has(r, "wall")) << r;
  EXPECT_TRUE(has(r, "| soft_weight | 10 |")) << r;
}

TEST(CeReport, HardConstraintsAreNamedAndMissingCountsPrintAsDash) {
  json s = summary("hard");
  s["ce"]["relaxed_qps"] = 600;
  s["ce"].erase("softened_samples");
  const std::string r = report(s);
  EXPECT_TRUE(has(r, "State constraints are hard")) << r;
  EXPECT_FALSE(has(r, "are soft")) << r;
  EXPECT_TRUE(has(r, "cuts into a state constraint: - of 1500")) << r;
  EXPECT_TRUE(has(r, "relaxed QPs: 600 (nominal 0)")) << r;
  EXPECT_TRUE(has(r, "| soft_weight | hard |")) << r;
  // A nominal run without constraint_max, and an old summary without a model: "-", no crash.
  s["ce"]["nominal"].erase("constraint_max");
  s.erase("model");
  const std::string t = report(s);
  EXPECT_TRUE(has(t,
                  "Final error in the weighted states: median 0.056, max 0.131, nominal "
                  "0.055. Closest approach to constraint 1: -0.515 (nominal run -)."))
      << t;
  // No certainty-equivalent controller: no section.
  s.erase("ce");
  EXPECT_FALSE(has(report(s), "certainty-equivalent baseline"));
}

}  // namespace
