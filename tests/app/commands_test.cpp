#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"

using tubempc::testing::runApp;

TEST(BenchCommand, PrintsTheDocumentedJson) {
  const auto c = runApp("bench --ce-rtis 30 --tube-rtis 4 --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  // The paper's settings and the shipped ones (the default scenario), in the same shape.
  for (const char* ctl : {"ce", "tube", "ce_shipped", "tube_shipped"}) {
    const auto& r = j.at(ctl);
    for (const char* k : {"median", "p99", "max"}) {
      EXPECT_GT(r.at("rti_us").at(k).get<double>(), 0.0) << ctl << " " << k;
      EXPECT_GT(r.at("feedback_us").at(k).get<double>(), 0.0) << ctl << " " << k;
    }
    // Every named phase does work; each is a part of every RTI, so its median is at most the
    // RTI's; "other" is the rest (the phases are disjoint).
    const double rtiMedian = r.at("rti_us").at("median").get<double>();
    for (const char* k : {"integration", "condensing", "qp"})
      EXPECT_GT(r.at("phases_us").at(k).get<double>(), 0.0) << ctl << " " << k;
    for (const char* k : {"integration", "condensing", "qp", "other"})
      EXPECT_LE(r.at("phases_us").at(k).get<double>(), rtiMedian) << ctl << " " << k;
    EXPECT_GE(r.at("phases_us").at("other").get<double>(), -1e-9) << ctl;
    EXPECT_LE(r.at("rti_us").at("median").get<double>(), r.at("rti_us").at("max").get<double>());
  }
  EXPECT_EQ(j.at("ce").at("rtis"), 30);
  EXPECT_EQ(j.at("tube").at("rtis"), 4);
  EXPECT_EQ(j.at("ce_shipped").at("rtis"), 30);
  EXPECT_EQ(j.at("tube_shipped").at("rtis"), 4);
  // What was measured: the paper's tube (3 RK4 steps, no terminal ingredients, one RTI per
  // sample) and the shipped one (examples/quadrotor.toml: 6 steps, P_T, 30 tail rows, 2 RTIs).
  const auto& paper = j.at("tube").at("settings");
  EXPECT_EQ(paper.at("steps"), 3);
  EXPECT_EQ(paper.at("terminal_residuals"), 0);
  EXPECT_EQ(paper.at("terminal_constraints"), 0);
  EXPECT_EQ(paper.at("iterations"), 1);
  const auto& shipped = j.at("tube_shipped").at("settings");
  EXPECT_EQ(shipped.at("steps"), 6);
  EXPECT_EQ(shipped.at("terminal_residuals"), 10);
  EXPECT_EQ(shipped.at("terminal_constraints"), 30);
  EXPECT_EQ(shipped.at("iterations"), 2);
  EXPECT_EQ(j.at("ce_shipped").at("settings").at("N"), 6);
}

TEST(BenchCommand, BadInputExitsWithStatus2) {
  for (const char* args : {"bench --ce-rtis 0", "bench --tube-rtis x", "bench --nope"}) {
    const auto c = runApp(args);
    EXPECT_EQ(c.status, 2) << args << ": " << c.out;
  }
}

TEST(ValidateCommand, CertaintyEquivalentSqpAgreesWithIpopt) {
  const auto c = runApp("validate --ce-only --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  const auto& ce = j.at("ce");
  EXPECT_LT(ce.at("rel_cost_diff").get<double>(), 1e-5);
  EXPECT_LT(ce.at("max_primal_diff").get<double>(), 1e-6);
  EXPECT_EQ(ce.at("ipopt_status"), "Solve_Succeeded");
  EXPECT_EQ(ce.at("sqp_status"), "ok");
  EXPECT_TRUE(j.at("pass").get<bool>());
}

// The tube NLP (105 controls, 3 intervals): both solvers end feasible at the same cost.
TEST(ValidateCommand, TubeSqpAgreesWithIpopt) {
  const auto c = runApp("validate --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  const auto& t = j.at("tube");
  EXPECT_LT(t.at("rel_cost_diff").get<double>(), 1e-5);
  EXPECT_LT(t.at("ipopt_violation").get<double>(), 1e-6);
  EXPECT_LT(t.at("sqp_violation").get<double>(), 1e-6);
  EXPECT_EQ(t.at("sqp_status"), "ok");
  const std::string st = t.at("ipopt_status");
  EXPECT_TRUE(st == "Solve_Succeeded" || st == "Solved_To_Acceptable_Level") << st;
  EXPECT_TRUE(j.at("pass").get<bool>());
}

// The threaded mode runs both loops and reports them; its plant never gets an input outside U.
TEST(RealtimeCommand, RunsBothLoopsAndReportsThem) {
  const auto c = runApp("realtime --duration 0.5 --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  EXPECT_GT(j.at("fast_rate_hz").get<double>(), 0.0);
  EXPECT_LE(j.at("fast_rate_hz").get<double>(), 5.01e4);
  EXPECT_GE(j.at("mpc_updates").get<int>(), 1);
  EXPECT_EQ(j.at("published").get<int>() + j.at("not_published").get<int>(),
            j.at("mpc_updates").get<int>());
  const auto& jit = j.at("period_jitter_us");
  EXPECT_LE(jit.at("median").get<double>(), jit.at("p99").get<double>());
  EXPECT_LE(jit.at("p99").get<double>(), jit.at("max").get<double>());
  EXPECT_EQ(j.at("input_bound_violations"), 0);
  EXPECT_EQ(runApp("realtime --duration 0").status, 2);
}
