// report.md from a synthetic summary: the key lines, units, and a missing controller; the
// model's names, constraint rows and time unit come from the summary's "model" block.
#include "tubempc/app/report.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>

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
      {"final_error", {{"median", 0.021}, {"p99", 0.03}, {"max", 0.0375}}}};
}

json quadrotorModel() {
  json states = json::array();
  for (const auto& [n, u] : {std::pair{"p_x", "m"},
                             {"p_y", "m"},
                             {"p_z", "m"},
                             {"v_x", "m/s"},
                             {"v_y", "m/s"},
                             {"v_z", "m/s"},
                             {"roll", "rad"},
                             {"pitch", "rad"},
                             {"roll rate", "rad/s"},
                             {"pitch rate", "rad/s"}})
    states.push_back({{"name", n}, {"unit", u}});
  return {
      {"name", "quadrotor"},
      {"time_unit", "s"},
      {"paper_model", true},
      {"states", states},
      {"inputs",
       {{{"name", "roll cmd"}, {"unit", "rad"}},
        {{"name", "pitch cmd"}, {"unit", "rad"}},
        {{"name", "thrust"}, {"unit", "m/s^2"}}}},
      {"constraints", {{{"text", "p_x <= 4"}, {"C", {1, 0, 0, 0, 0, 0, 0, 0, 0, 0}}, {"c", 4.0}}}},
      {"weighted_states", {0, 1, 2}},
      {"plot_states", {0, 2}}};
}

json fullSummary() {
  json ce = timing(143.0, 6.6);
  ce.update({{"violating_runs", 37},
             {"max_violation", 0.39},
             {"rti_failures", 51},
             {"constraint_max", {0.39}}});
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
               {"constraint_max", {-0.09}},
               {"exit_tol", 1e-6}});
  return {{"scenario", "quadrotor-terminal"},
          {"runs", 200},
          {"seed", 7},
          {"model", quadrotorModel()},
          {"duration", 6.0},
          {"settings",
           {{"ce", {{"N", 6}, {"steps", 18}, {"period", 0.2}, {"shift", true}}},
            {"tube",
             {{"N", 3}, {"iterations", 1}, {"terminal", {{"braking", 0.6}, {"cost", "lqr"}}}}}}},
          {"ce", ce},
          {"tube", tube},
          {"figures", {"fig2_ce.png", "constraints.png"}},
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
  EXPECT_TRUE(has(r, "| model | quadrotor |")) << r;
  EXPECT_TRUE(has(r,
                  "| states | p_x [m], p_y [m], p_z [m], v_x [m/s], v_y [m/s], v_z [m/s], "
                  "roll [rad], pitch [rad], roll rate [rad/s], pitch rate [rad/s] |"))
      << r;
  EXPECT_TRUE(has(r, "| inputs | roll cmd [rad], pitch cmd [rad], thrust [m/s^2] |")) << r;
  EXPECT_TRUE(has(r, "| state constraint 1 | `p_x <= 4` |")) << r;
  EXPECT_FALSE(has(r, "state constraint 2")) << r;
  // Settings: the union of keys, nested ones dotted, "-" where a controller lacks one.
  EXPECT_TRUE(has(r, "| setting | certainty-equivalent | tube |")) << r;
  EXPECT_TRUE(has(r, "| N | 6 | 3 |")) << r;
  EXPECT_TRUE(has(r, "| shift | true | - |")) << r;
  EXPECT_TRUE(has(r, "| terminal.braking | - | 0.6 |")) << r;
  EXPECT_TRUE(has(r, "| terminal.cost | - | lqr |")) << r;
  // Outcome.
  EXPECT_TRUE(has(r, "| metric | certainty-equivalent | tube |")) << r;
  EXPECT_TRUE(has(r, "| runs that crossed a state constraint | 37 | 0 |")) << r;
  EXPECT_TRUE(has(r, "| max violation (constraint units) | 0.39 | 0 |")) << r;
  // -constraint_max: negative where a run crossed the row.
  EXPECT_TRUE(has(r, "| closest approach to `p_x <= 4` | -0.39 | 0.09 |")) << r;
  EXPECT_TRUE(has(r, "| tube exits | - | 0 |")) << r;
  EXPECT_TRUE(has(r, "| max tube ratio (x-q)' Q^-1 (x-q) | - | 0.9992 |")) << r;
  EXPECT_TRUE(has(r, "| fallbacks | - | 2 |")) << r;
  EXPECT_TRUE(has(r, "| certification failures | - | 1 |")) << r;
  EXPECT_TRUE(has(r, "| RTI failures | 51 | 3 |")) << r;
  EXPECT_TRUE(has(
      r, "| final error in p_x, p_y, p_z (m), median / max | 0.021 / 0.0375 | 0.021 / 0.0375 |"))
      << r;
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
  EXPECT_TRUE(has(r, "![constraints.png](constraints.png)")) << r;
  EXPECT_TRUE(has(r, "trajectories in (t [s], p_x [m], p_z [m]).")) << r;
  EXPECT_TRUE(has(r,
                  "g_k(t) = C_k^T x - c_k of every recorded run of both controllers for each "
                  "state constraint row k (k = 1: `p_x <= 4`), over t [s]; 0 = the constraint"))
      << r;
  EXPECT_FALSE(has(r, "fig4_tube_mpc.png")) << r;
  EXPECT_TRUE(has(r, "Note: drawn by figures.py")) << r;
  EXPECT_TRUE(has(r, "may cross a state constraint (here 37 of 200 runs did)")) << r;
  EXPECT_TRUE(has(r, "any run that crosses one is a failure (here 0 of 200 runs did)")) << r;
  // The quadrotor is the paper's model: no caveat under the timing table.
  EXPECT_FALSE(has(r, "not for this run's model")) << r;
  EXPECT_FALSE(has(r, "wall")) << r;
}

TEST_F(ReportTest, AMissingControllerHasNoColumn) {
  json s = fullSummary();
  s.erase("tube");
  s["settings"].erase("tube");
  s["figures"] = json::array();
  const std::string r = write(s);
  EXPECT_TRUE(has(r, "| metric | certainty-equivalent |\n")) << r;
  EXPECT_TRUE(has(r, "| setting | certainty-equivalent |\n")) << r;
  EXPECT_TRUE(has(r, "| runs that crossed a state constraint | 37 |\n")) << r;
  EXPECT_TRUE(has(r, "| closest approach to `p_x <= 4` | -0.39 |\n")) << r;
  EXPECT_TRUE(has(r, "| total RTI, median | 143 us | - |")) << r;
  EXPECT_TRUE(has(r, "| feedback law mu, median | - | - | 20 us | - |")) << r;
  EXPECT_TRUE(has(r, "No figures were drawn.")) << r;
  EXPECT_FALSE(has(r, "![")) << r;
  EXPECT_FALSE(has(r, "is a failure (here")) << r;

  s = fullSummary();
  s.erase("ce");
  const std::string t = write(s);
  EXPECT_TRUE(has(t, "| metric | tube |\n")) << t;
  EXPECT_TRUE(has(t, "| tube exits | 0 |\n")) << t;
  EXPECT_TRUE(has(t, "| closest approach to `p_x <= 4` | 0.09 |\n")) << t;
  EXPECT_TRUE(has(t, "| total RTI, median | - | 3.9 ms |")) << t;
}

TEST_F(ReportTest, ToleratesAnAlmostEmptySummary) {
  const std::string r = write(json::object());
  EXPECT_TRUE(has(r, "# tubempc run: -\n")) << r;
  EXPECT_TRUE(has(r, "| model | - |")) << r;
  EXPECT_TRUE(has(r, "| state constraints | - |")) << r;
  EXPECT_TRUE(has(r, "No settings recorded.")) << r;
  EXPECT_TRUE(has(r, "No controller was run.")) << r;
  EXPECT_TRUE(has(r, "No figures were drawn.")) << r;
  // Wrong types print as they are or "-", never throw.
  json s = fullSummary();
  s["ce"]["violating_runs"] = "many";
  s["tube"]["constraint_max"] = nullptr;
  s["tube"]["final_error"].erase("max");
  s["model"]["states"][2] = "not an object";
  s["model"]["weighted_states"] = {0, "two", 2};
  s["model"]["time_unit"] = 60;
  s["figures"] = "not a list";
  const std::string t = write(s);
  EXPECT_TRUE(has(t, "| runs that crossed a state constraint | many | 0 |")) << t;
  EXPECT_TRUE(has(t, "| closest approach to `p_x <= 4` | -0.39 | - |")) << t;
  // An unnamed state prints as its CSV column, a bad index as "-"; mixed units print none.
  EXPECT_TRUE(has(t, "| final error in p_x, -, x3, median / max | 0.021 / 0.0375 | 0.021 / - |"))
      << t;
  EXPECT_TRUE(has(t, "| duration | 6 |")) << t;
}

// A summary of an older run, without "model" (it had "wall" and "max_x1"): a report with "-"
// where the model would have named things, and nothing invented about the wall.
TEST_F(ReportTest, ASummaryWithoutAModelStillGetsAReport) {
  json s = fullSummary();
  s.erase("model");
  s["wall"] = 4.0;
  s["ce"]["max_x1"] = 4.39;
  s["figures"] = {"fig2_ce.png", "x1_wall.png"};
  const std::string r = write(s);
  EXPECT_TRUE(has(r, "| model | - |")) << r;
  EXPECT_TRUE(has(r, "| state constraints | - |")) << r;
  EXPECT_TRUE(has(r, "| duration | 6 |")) << r;
  EXPECT_TRUE(has(r, "| runs that crossed a state constraint | 37 | 0 |")) << r;
  // constraint_max still has its rows, named by their number.
  EXPECT_TRUE(has(r, "| closest approach to constraint 1 | -0.39 | 0.09 |")) << r;
  EXPECT_TRUE(has(r,
                  "| final error in the weighted states, median / max | 0.021 / 0.0375 | "
                  "0.021 / 0.0375 |"))
      << r;
  EXPECT_TRUE(has(r, "trajectories in (t, -, -).")) << r;
  EXPECT_TRUE(has(r, "![x1_wall.png](x1_wall.png)\n\nx1_wall.png\n")) << r;
  EXPECT_FALSE(has(r, "wall |")) << r;
  EXPECT_FALSE(has(r, "max x1")) << r;
}

// A model that is not the quadrotor: a reactor with 2 states and 2 constraint rows, in minutes.
TEST_F(ReportTest, AReactorModelIsReportedInItsOwnNamesAndUnits) {
  json s = fullSummary();
  s["scenario"] = "cstr";
  s["model"] = {{"name", "cstr"},
                {"time_unit", "min"},
                {"states", {{{"name", "C_A"}, {"unit", "mol/L"}}, {{"name", "T"}, {"unit", "K"}}}},
                {"inputs", {{{"name", "T_c"}, {"unit", "K"}}}},
                {"constraints",
                 {{{"text", "T - 350 <= 10"}, {"C", {0, 1}}, {"c", 360.0}},
                  {{"text", "-(C_A - 0.5) <= 0.3"}, {"C", {-1, 0}}, {"c", -0.2}}}},
                {"weighted_states", {0, 1}},
                {"plot_states", {0, 1}}};
  s["ce"]["constraint_max"] = {1.5, -0.05};
  s["ce"]["nominal"] = {{"final_error", 0.4}, {"constraint_max", {-2.0, -0.1}}};
  s["tube"]["constraint_max"] = {-3.25, -0.125};
  s["settings"] = {{"ce", {{"N", 10}, {"soft_weight", 10.0}}},
                   {"tube", {{"N", 5}, {"delay", 0.05}}}};
  s["figures"] = {"fig2_ce.png", "fig4_tube_mpc.png", "constraints.png"};
  const std::string r = write(s);
  EXPECT_TRUE(has(r, "| model | cstr |")) << r;
  EXPECT_TRUE(has(r, "| duration | 6 min |")) << r;
  EXPECT_TRUE(has(r, "| states | C_A [mol/L], T [K] |")) << r;
  EXPECT_TRUE(has(r, "| inputs | T_c [K] |")) << r;
  EXPECT_TRUE(has(r, "| state constraint 1 | `T - 350 <= 10` |")) << r;
  EXPECT_TRUE(has(r, "| state constraint 2 | `-(C_A - 0.5) <= 0.3` |")) << r;
  EXPECT_TRUE(has(r, "| closest approach to `T - 350 <= 10` | -1.5 | 3.25 |")) << r;
  EXPECT_TRUE(has(r, "| closest approach to `-(C_A - 0.5) <= 0.3` | 0.05 | 0.125 |")) << r;
  // Mixed units: the final error has none.
  EXPECT_TRUE(has(r, "| final error in C_A, T, median / max | 0.021 / 0.0375 | 0.021 / 0.0375 |"))
      << r;
  EXPECT_TRUE(has(r, "Final error in C_A, T: median 0.021, max 0.0375, nominal 0.4.")) << r;
  EXPECT_TRUE(has(r,
                  "Closest approach to `T - 350 <= 10`: -1.5 (nominal run 2); to "
                  "`-(C_A - 0.5) <= 0.3`: 0.05 (nominal run 0.1)."))
      << r;
  EXPECT_TRUE(has(r, "per unit of excess and of time (min).")) << r;
  EXPECT_TRUE(has(r, "`tube.delay` = 0.05 min from")) << r;
  EXPECT_TRUE(has(r, "trajectories in (t [min], C_A [mol/L], T [K]).")) << r;
  EXPECT_TRUE(has(r, "in the nominal run, in (t [min], C_A [mol/L], T [K]).")) << r;
  EXPECT_TRUE(has(r,
                  "(k = 1: `T - 350 <= 10`, k = 2: `-(C_A - 0.5) <= 0.3`), over t [min]; 0 = the "
                  "constraint"))
      << r;
  EXPECT_TRUE(has(r, "not for this run's model (cstr)")) << r;
  // Nothing of the quadrotor: no wall, no x1, no metres or seconds.
  for (const char* q : {"wall", "x1", "x3", "(m)", " m,", " s ", "metre", "position", "brak"})
    EXPECT_FALSE(has(r, q)) << q << "\n" << r;
}

// A model without state constraints: no rows, and the prose says so.
TEST_F(ReportTest, AModelWithoutStateConstraints) {
  json s = fullSummary();
  s["model"]["constraints"] = json::array();
  s["ce"].erase("constraint_max");
  s["tube"].erase("constraint_max");
  const std::string r = write(s);
  EXPECT_TRUE(has(r, "| state constraints | none |")) << r;
  EXPECT_FALSE(has(r, "closest approach")) << r;
  EXPECT_TRUE(has(r, "the model has no state constraints")) << r;
}

// The verdict comes first: a collapse in bold before the scenario, a held run plainly.
TEST_F(ReportTest, TheVerdictOpensTheReport) {
  json s = fullSummary();
  s["tube"]["verdict"] = {{"status", "collapsed"},
                          {"headline", "COLLAPSED: tubes expired in 2 of 2 runs"}};
  s["ce"]["verdict"] = {{"status", "ok"}, {"headline", "ok"}};
  const std::string r = write(s);
  const auto verdict = r.find("## Verdict");
  ASSERT_NE(verdict, std::string::npos) << r;
  EXPECT_LT(verdict, r.find("scenario")) << r;
  EXPECT_TRUE(has(r, "- tube: **COLLAPSED: tubes expired in 2 of 2 runs**")) << r;
  EXPECT_TRUE(has(r, "- certainty-equivalent: ok\n")) << r;
  // An older summary without verdicts: no section.
  EXPECT_FALSE(has(write(fullSummary()), "## Verdict"));
}

TEST_F(ReportTest, ThrowsWhenTheFileCannotBeWritten) {
  EXPECT_THROW(tubempc::app::writeReport(fullSummary(), (dir_ / "no" / "such").string()),
               tubempc::InvalidInput);
}

}  // namespace
