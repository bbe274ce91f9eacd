// report.md from a synthetic summary: the key lines, units, and a missing controller.
#include "tubempc/app/report.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tubempc/core/error.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tubempc_report_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const json& s) {
    tubempc::app::writeReport(s, dir_.string());
    std::ifstream f(dir_ / "report.md");
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }

  fs::path dir_;
};

json timing(double rti, double feedback) {
  return {
      {"rti_us", {{"median", rti}, {"p99", 1.3 * rti}, {"max", 2 * rti}}},
      {"phases_us",
       {{"integration", 0.5 * rti}, {"condensing", 0.3 * rti}, {"qp", 0.1 * rti}, {"other", 1.5}}},
      {"feedback_us", {{"median", feedback}, {"p99", 2 * feedback}, {"max", 3 * feedback}}},
      {"final_position_error", {{"median", 0.021}, {"max", 0.0375}}}};
}

json fullSummary() {
  json ce = timing(143.0, 6.6);
  ce.update(
      {{"violating_runs", 37}, {"max_violation", 0.39}, {"rti_failures", 51}, {"max_x1", 4.39}});
  json tube = timing(3900.0, 220.0);
  tube.update({{"violating_runs", 0},
               {"max_violation", 0.0},
               {"tube_exits", 0},
               {"max_tube_ratio", 0.9992},
               {"input_bound_violations", 0},
               {"fallbacks", 2},
               {"certification_failures", 1},
               {"rti_failures", 3},
               {"feedback_law_ns", {{"median", 11.4}, {"p99", 30.0}}},
               {"max_x1", 3.91},
               {"exit_tol", 1e-6}});
  return {{"scenario", "quadrotor-terminal"},
          {"runs", 200},
          {"seed", 7},
          {"wall", 4.0},
          {"duration", 6.0},
          {"settings",
           {{"ce", {{"N", 6}, {"steps", 18}, {"period", 0.2}, {"shift", true}}},
            {"tube",
             {{"N", 3}, {"iterations", 1}, {"terminal", {{"braking", 0.6}, {"cost", "lqr"}}}}}}},
          {"ce", ce},
          {"tube", tube},
          {"figures", {"fig2_ce.png", "x1_wall.png"}},
          {"figures_note", "drawn by figures.py"}};
}

bool has(const std::string& text, const std::string& line) {
  return text.find(line) != std::string::npos;
}

TEST_F(ReportTest, WritesEverySectionWithBothControllers) {
  const std::string r = write(fullSummary());
  EXPECT_TRUE(has(r, "# tubempc run: quadrotor-terminal\n")) << r;
  for (const char* s :
       {"## Scenario", "### Settings", "## Outcome", "## Timing (Table II)", "## Figures"})
    EXPECT_TRUE(has(r, std::string("\n") + s + "\n")) << s << "\n" << r;
  EXPECT_TRUE(has(r, "| runs | 200 |")) << r;
  EXPECT_TRUE(has(r, "| seed | 7 |")) << r;
  EXPECT_TRUE(has(r, "| duration | 6 s |")) << r;
  EXPECT_TRUE(has(r, "| wall | x1 <= 4 m |")) << r;
  // Settings: the union of keys, nested ones dotted, "-" where a controller lacks one.
  EXPECT_TRUE(has(r, "| setting | certainty-equivalent | tube |")) << r;
  EXPECT_TRUE(has(r, "| N | 6 | 3 |")) << r;
  EXPECT_TRUE(has(r, "| shift | true | - |")) << r;
  EXPECT_TRUE(has(r, "| terminal.braking | - | 0.6 |")) << r;
  EXPECT_TRUE(has(r, "| terminal.cost | - | lqr |")) << r;
  // Outcome.
  EXPECT_TRUE(has(r, "| metric | certainty-equivalent | tube |")) << r;
  EXPECT_TRUE(has(r, "| runs that crossed the wall | 37 | 0 |")) << r;
  EXPECT_TRUE(has(r, "| max x1 (m) | 4.39 | 3.91 |")) << r;
  EXPECT_TRUE(has(r, "| tube exits | - | 0 |")) << r;
  EXPECT_TRUE(has(r, "| max tube ratio (x-q)' Q^-1 (x-q) | - | 0.9992 |")) << r;
  EXPECT_TRUE(has(r, "| fallbacks | - | 2 |")) << r;
  EXPECT_TRUE(has(r, "| certification failures | - | 1 |")) << r;
  EXPECT_TRUE(has(r, "| RTI failures | 51 | 3 |")) << r;
  EXPECT_TRUE(has(r, "| final position error, median (m) | 0.021 | 0.021 |")) << r;
  EXPECT_TRUE(has(r, "| final position error, max (m) | 0.0375 | 0.0375 |")) << r;
  // Timing, with units chosen per value, and the reference columns.
  EXPECT_TRUE(has(r,
                  "| phase | this machine (CE) | this machine (tube) | paper (ACADO, 1.7 GHz) | "
                  "ACADO rebuilt on a machine like ours |"))
      << r;
  EXPECT_TRUE(has(r,
                  "| total RTI, median | 143 us | 3.9 ms | CE 159 us (mean), tube 81.6 ms | "
                  "CE 19 us (preparation 12 us + feedback 7 us), tube 4.9 ms |"))
      << r;
  EXPECT_TRUE(has(r, "| total RTI, max | 286 us | 7.8 ms |")) << r;
  EXPECT_TRUE(has(r,
                  "| integration and sensitivities | 71.5 us | 1.95 ms | tube 77.3 ms | "
                  "tube 1.9 ms |"))
      << r;
  EXPECT_TRUE(has(r, "| QP | 14.3 us | 390 us | tube 0.6 ms (qpOASES) |")) << r;
  EXPECT_TRUE(has(r, "| feedback phase, median | 6.6 us | 220 us | - | CE 7 us, tube 0.87 ms |"))
      << r;
  EXPECT_TRUE(has(r, "| feedback law mu, median | - | 11.4 ns | 20 us | - |")) << r;
  // Figures: links to the listed files only, the note, and the numbers of this run.
  EXPECT_TRUE(has(r, "![fig2_ce.png](fig2_ce.png)")) << r;
  EXPECT_TRUE(has(r, "![x1_wall.png](x1_wall.png)")) << r;
  EXPECT_FALSE(has(r, "fig4_tube_mpc.png")) << r;
  EXPECT_TRUE(has(r, "Note: drawn by figures.py")) << r;
  EXPECT_TRUE(has(r, "crosses the wall (here 37 of 200)")) << r;
  EXPECT_TRUE(has(r, "behind the wall (here 0 of 200)")) << r;
}

TEST_F(ReportTest, AMissingControllerHasNoColumn) {
  json s = fullSummary();
  s.erase("tube");
  s["settings"].erase("tube");
  s["figures"] = json::array();
  const std::string r = write(s);
  EXPECT_TRUE(has(r, "| metric | certainty-equivalent |\n")) << r;
  EXPECT_TRUE(has(r, "| setting | certainty-equivalent |\n")) << r;
  EXPECT_TRUE(has(r, "| runs that crossed the wall | 37 |\n")) << r;
  EXPECT_TRUE(has(r, "| total RTI, median | 143 us | - |")) << r;
  EXPECT_TRUE(has(r, "| feedback law mu, median | - | - | 20 us | - |")) << r;
  EXPECT_TRUE(has(r, "No figures were drawn.")) << r;
  EXPECT_FALSE(has(r, "![")) << r;
  EXPECT_FALSE(has(r, "behind the wall (here")) << r;

  s = fullSummary();
  s.erase("ce");
  const std::string t = write(s);
  EXPECT_TRUE(has(t, "| metric | tube |\n")) << t;
  EXPECT_TRUE(has(t, "| tube exits | 0 |\n")) << t;
  EXPECT_TRUE(has(t, "| total RTI, median | - | 3.9 ms |")) << t;
}

TEST_F(ReportTest, ToleratesAnAlmostEmptySummary) {
  const std::string r = write(json::object());
  EXPECT_TRUE(has(r, "# tubempc run: -\n")) << r;
  EXPECT_TRUE(has(r, "| wall | - |")) << r;
  EXPECT_TRUE(has(r, "No settings recorded.")) << r;
  EXPECT_TRUE(has(r, "No controller was run.")) << r;
  EXPECT_TRUE(has(r, "No figures were drawn.")) << r;
  // Wrong types print as they are or "-", never throw.
  json s = fullSummary();
  s["ce"]["violating_runs"] = "many";
  s["tube"]["max_x1"] = nullptr;
  s["figures"] = "not a list";
  const std::string t = write(s);
  EXPECT_TRUE(has(t, "| runs that crossed the wall | many | 0 |")) << t;
  EXPECT_TRUE(has(t, "| max x1 (m) | 4.39 | - |")) << t;
}

TEST_F(ReportTest, ThrowsWhenTheFileCannotBeWritten) {
  EXPECT_THROW(tubempc::app::writeReport(fullSummary(), (dir_ / "no" / "such").string()),
               tubempc::InvalidInput);
}

}  // namespace
