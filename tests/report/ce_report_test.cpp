// report.md's certainty-equivalent section and rows: the soft wall's weight, the samples that
// cut into it and the relaxed QPs, from a synthetic summary; hard constraints are named.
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
          {"settings", {{"ce", {{"N", 6}, {"soft_weight", weight}}}}},
          {"ce",
           {{"violating_runs", 50},
            {"samples", 1500},
            {"softened_samples", 600},
            {"relaxed_qps", 0},
            {"max_slack", 0.515},
            {"final_position_error", {{"median", 0.056}, {"max", 0.131}}},
            {"nominal",
             {{"samples", 30},
              {"softened_samples", 12},
              {"relaxed_qps", 0},
              {"final_position_error", 0.055}}}}}};
}

TEST(CeReport, SoftWallSectionAndRows) {
  const std::string r = report(summary(10.0));
  EXPECT_TRUE(has(r, "\n## The certainty-equivalent baseline\n")) << r;
  EXPECT_TRUE(has(r, "`ce.soft_weight` = 10 per metre of excess and second")) << r;
  EXPECT_TRUE(has(r,
                  "cuts into the wall: 600 of 1500 (nominal run 12 of 30); relaxed QPs: 0 "
                  "(nominal 0). Final position error: median 0.056 m, max 0.131 m, nominal "
                  "0.055 m."))
      << r;
  EXPECT_TRUE(has(r, "The weight trades excess against tracking")) << r;
  EXPECT_TRUE(has(r, "| samples with an active slack (soft wall cut into) | 600 |")) << r;
  EXPECT_TRUE(has(r, "| relaxed QPs (infeasible, solved relaxed) | 0 |")) << r;
  EXPECT_TRUE(has(r, "| max slack (m) | 0.515 |")) << r;
  EXPECT_TRUE(has(r, "| soft_weight | 10 |")) << r;
}

TEST(CeReport, HardConstraintsAreNamedAndMissingCountsPrintAsDash) {
  json s = summary("hard");
  s["ce"]["relaxed_qps"] = 600;
  s["ce"].erase("softened_samples");
  const std::string r = report(s);
  EXPECT_TRUE(has(r, "State constraints are hard")) << r;
  EXPECT_FALSE(has(r, "are soft")) << r;
  EXPECT_TRUE(has(r, "cuts into the wall: - of 1500")) << r;
  EXPECT_TRUE(has(r, "relaxed QPs: 600 (nominal 0)")) << r;
  EXPECT_TRUE(has(r, "| soft_weight | hard |")) << r;
  // No certainty-equivalent controller: no section.
  s.erase("ce");
  EXPECT_FALSE(has(report(s), "certainty-equivalent baseline"));
}

}  // namespace
