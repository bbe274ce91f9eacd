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
  for (const char* ctl : {"ce", "tube"}) {
    const auto& r = j.at(ctl);
    for (const char* k : {"median", "p99", "max"}) {
      EXPECT_GT(r.at("rti_us").at(k).get<double>(), 0.0) << ctl << " " << k;
      EXPECT_GT(r.at("feedback_us").at(k).get<double>(), 0.0) << ctl << " " << k;
    }
    for (const char* k : {"integration", "condensing", "qp", "other"})
      EXPECT_GE(r.at("phases_us").at(k).get<double>(), 0.0) << ctl << " " << k;
    EXPECT_LE(r.at("rti_us").at("median").get<double>(), r.at("rti_us").at("max").get<double>());
  }
  EXPECT_EQ(j.at("ce").at("rtis"), 30);
  EXPECT_EQ(j.at("tube").at("rtis"), 4);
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

