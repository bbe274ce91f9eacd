// `tubempc run`: bad configurations exit with status 2 and write nothing; a small run writes
// summary.json in the documented shape, the trajectory CSVs and report.md, and its exit
// status says whether the tube controller kept its guarantees.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;
using tubempc::testing::runApp;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / ("tubempc_run_" + name);
  fs::remove_all(p);
  return p;
}

fs::path writeConfig(const std::string& name, const std::string& toml) {
  const fs::path p = scratch(name + ".toml");
  std::ofstream(p) << toml;
  return p;
}

TEST(RunCommand, BadConfigurationExitsWithStatus2AndWritesNothing) {
  const struct {
    const char* name;
    const char* toml;
    const char* message;
  } cases[] = {
      {"unknown", "[sim]\nrunz = 3\n", "sim.runz"},
      {"type", "[sim]\nruns = \"many\"\n", "sim.runs"},
      {"order", "[tube]\nlambda_min = 5.0\nlambda_max = 1.0\n", "tube.lambda_min"},
      {"qw", "[model]\nQw = [0.01, -0.09, 0.25]\n", "model.Qw"},
      {"wall", "[task]\nx0 = [4.5, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n", "task.x0"},
      {"syntax", "[sim\nruns = 3\n", "line"},
  };
  for (const auto& c : cases) {
    const fs::path cfg = writeConfig(c.name, c.toml);
    const fs::path out = scratch(std::string(c.name) + "_out");
    const auto r = runApp("run " + cfg.string() + " --out " + out.string() + " -q --no-figures");
    EXPECT_EQ(r.status, 2) << c.name << ": " << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.name << ": " << r.out;
    EXPECT_FALSE(fs::exists(out)) << c.name << ": something was written";
  }
  const auto missing = runApp("run /nonexistent/scenario.toml -q --no-figures");
  EXPECT_EQ(missing.status, 2) << missing.out;
  const auto badController = runApp("run --controller mpc -q --no-figures");
  EXPECT_EQ(badController.status, 2) << badController.out;
}

TEST(RunCommand, WritesTheDocumentedSummaryCsvsAndReport) {
  // Two seconds of simulated time at a 0.1 ms fine period, two disturbed runs.
  const fs::path cfg = writeConfig("small", R"(scenario = "small"
[sim]
duration = 2.0
fine_period = 1e-4
runs = 2
)");
  const fs::path out = scratch("small_out");
  const auto r = runApp("run " + cfg.string() + " --out " + out.string() + " -q --no-figures");
  ASSERT_TRUE(r.status == 0 || r.status == 1) << r.out;
  std::ifstream f(out / "summary.json");
  ASSERT_TRUE(f.good()) << r.out;
  const auto s = nlohmann::json::parse(f);
  EXPECT_EQ(s.at("scenario"), "small");
  EXPECT_EQ(s.at("runs"), 2);
  EXPECT_EQ(s.at("seed"), 1);
  auto expectStats = [](const nlohmann::json& j, const char* key) {
    for (const char* k : {"median", "max"}) EXPECT_TRUE(j.at(key).at(k).is_number()) << key;
  };
  for (const char* c : {"ce", "tube"}) {
    const auto& j = s.at(c);
    // A run violates when its largest excess is positive: none do iff the maximum is 0.
    const int violating = j.at("violating_runs");
    EXPECT_LE(violating, 2);
    EXPECT_EQ(violating == 0, j.at("max_violation").get<double>() == 0.0) << c;
    expectStats(j, "final_error");
    expectStats(j, "rti_us");
    EXPECT_TRUE(j.at("rti_us").at("p99").is_number());
  }
  const auto& t = s.at("tube");
  // An exit is a fine step with ratio > 1 + exit_tol; the disturbance moves the state off
  // the centre; at most one fallback per sample.
  EXPECT_EQ(t.at("tube_exits") == 0,
            t.at("max_tube_ratio").get<double>() <= 1.0 + t.at("exit_tol").get<double>());
  EXPECT_GT(t.at("max_tube_ratio").get<double>(), 0.0);
  EXPECT_LE(t.at("fallbacks").get<int>(), t.at("samples").get<int>());
  for (const char* k : {"integration", "condensing", "qp", "other"})
    EXPECT_TRUE(t.at("phases_us").at(k).is_number()) << k;
  EXPECT_GT(t.at("feedback_law_ns").at("median").get<double>(), 0.0);
  EXPECT_GE(t.at("feedback_law_ns").at("p99").get<double>(),
            t.at("feedback_law_ns").at("median").get<double>());
  // The exit status is the tube controller's verdict.
  const bool held = t.at("violating_runs") == 0 && t.at("tube_exits") == 0 &&
                    t.at("input_bound_violations") == 0 &&
                    !t.at("nominal").at("violated").get<bool>();
  EXPECT_EQ(r.status, held ? 0 : 1);
  // CSVs: the header, then rows of the nominal run (-1) and the recorded runs.
  for (const char* name : {"trajectories_ce.csv", "trajectories_tube.csv", "tubes.csv"}) {
    std::ifstream csv(out / name);
    std::string header, row;
    ASSERT_TRUE(std::getline(csv, header)) << name;
    ASSERT_TRUE(std::getline(csv, row)) << name;
    EXPECT_EQ(std::count(header.begin(), header.end(), ','),
              std::count(row.begin(), row.end(), ','))
        << name;
  }
  std::ifstream report(out / "report.md");
  const std::string text((std::istreambuf_iterator<char>(report)), {});
  EXPECT_NE(text.find("small"), std::string::npos);
  EXPECT_NE(text.find("159"), std::string::npos) << "the paper's CE RTI beside ours";
  EXPECT_FALSE(fs::exists(out / ".partial"));
}

// Acceptance on a smaller run of the default scenario: the tube controller keeps
// the wall, its tubes and its input bounds in every run and settles near hover; the
// certainty-equivalent controller crosses the wall, as in the paper's Fig. 2.
TEST(RunCommand, DefaultScenarioTubeKeepsTheWallAndCertaintyEquivalentCrossesIt) {
  const fs::path cfg = writeConfig("accept", "[sim]\nruns = 4\nfine_period = 1e-4\n");
  const fs::path out = scratch("accept_out");
  const auto r = runApp("run " + cfg.string() + " --out " + out.string() + " -q --no-figures");
  EXPECT_EQ(r.status, 0) << r.out;
  std::ifstream f(out / "summary.json");
  ASSERT_TRUE(f.good()) << r.out;
  const auto s = nlohmann::json::parse(f);
  const auto& t = s.at("tube");
  EXPECT_EQ(t.at("violating_runs"), 0);
  EXPECT_FALSE(t.at("nominal").at("violated").get<bool>());
  EXPECT_EQ(t.at("tube_exits"), 0);
  EXPECT_LE(t.at("max_tube_ratio").get<double>(), 1.0);
  EXPECT_EQ(t.at("input_bound_violations"), 0);
  EXPECT_LT(t.at("final_error").at("max").get<double>(), 0.2);
  EXPECT_LT(t.at("constraint_max").at(0).get<double>(), 0.0);  // x1 - wall
  EXPECT_GT(s.at("ce").at("violating_runs").get<int>(), 0);
  EXPECT_TRUE(s.at("ce").at("nominal").at("violated").get<bool>());
  // ... counts the samples that cut into its soft wall, and returns to the target.
  const auto& c = s.at("ce");
  EXPECT_GT(c.at("softened_samples").get<int>(), 0);
  EXPECT_EQ(c.at("relaxed_qps"), 0);
  EXPECT_LE(c.at("final_error").at("median").get<double>(), 0.2);
  EXPECT_LE(c.at("nominal").at("final_error").get<double>(), 0.2);
}

// Every registered model other than the quadrotor runs end to end from its scenario file with
// the automatic bounder: the summary names the model's states and constraint rows, the CSVs
// have its columns, and tube MPC keeps its guarantees.
TEST(RunCommand, EveryModelRunsFromItsScenarioFile) {
  for (const std::string& name : tubempc::testing::modelsWithScenarioFiles()) {
    const fs::path cfg = fs::path(TUBEMPC_SOURCE_DIR) / "models" / name / "scenario.toml";
    const fs::path out = scratch(std::string(name) + "_model_out");
    const auto r =
        runApp("run " + cfg.string() + " --runs 2 --out " + out.string() + " -q --no-figures");
    EXPECT_EQ(r.status, 0) << name << ": " << r.out;
    std::ifstream f(out / "summary.json");
    ASSERT_TRUE(f.good()) << r.out;
    const auto s = nlohmann::json::parse(f);
    const auto& m = s.at("model");
    EXPECT_EQ(m.at("name"), name);
    const int nx = static_cast<int>(m.at("states").size());
    const int nu = static_cast<int>(m.at("inputs").size());
    const auto& t = s.at("tube");
    EXPECT_EQ(t.at("violating_runs"), 0) << name;
    EXPECT_EQ(t.at("tube_exits"), 0) << name;
    EXPECT_EQ(t.at("input_bound_violations"), 0) << name;
    EXPECT_EQ(t.at("constraint_max").size(), m.at("constraints").size()) << name;
    for (const auto& v : t.at("constraint_max")) EXPECT_LE(v.get<double>(), 0.0) << name;
    std::ifstream csv(out / "trajectories_tube.csv");
    std::string header;
    ASSERT_TRUE(std::getline(csv, header));
    EXPECT_EQ(std::count(header.begin(), header.end(), ','), 1 + 3 * nx + nu) << header;
    // The zero-order mode of the same scenario keeps the same guarantees (docs/method.md
    // section 10), in its own summary block.
    const fs::path zout = scratch(std::string(name) + "_model_zo_out");
    const auto z = runApp("run " + cfg.string() + " --controller tube-zo --runs 2 --out " +
                          zout.string() + " -q --no-figures");
    EXPECT_EQ(z.status, 0) << name << ": " << z.out;
    std::ifstream zf(zout / "summary.json");
    ASSERT_TRUE(zf.good()) << z.out;
    const auto zs = nlohmann::json::parse(zf);
    ASSERT_TRUE(zs.contains("tube_zero_order")) << name;
    const auto& zt = zs.at("tube_zero_order");
    EXPECT_EQ(zt.at("violating_runs"), 0) << name;
    EXPECT_EQ(zt.at("tube_exits"), 0) << name;
    EXPECT_EQ(zt.at("input_bound_violations"), 0) << name;
    // A fallback is safe (the previous tube's law stays valid), and on the CSTR its count is
    // chaotic: c7cd9fd's program fell back in 19 of 400 samples over 10 runs, and in 71 and 102
    // of 400 with eps or w_K changed by 1e-5 relative (docs/performance.md, "The zero-order
    // tube mode"). So the bound is a quarter of the samples: mostly published, not a count.
    EXPECT_LE(zt.at("fallbacks").get<int>(), zt.at("samples").get<int>() / 4) << name;
  }
}

// `--controller tube-zo`: the zero-order mode alone, in its own summary block
// ("tube_zero_order"; no "tube", no "ce"), its settings saying so, its per-run tracking costs
// read back (one per run), and the report naming the mode.
TEST(RunCommand, ZeroOrderModeWritesItsOwnBlock) {
  const fs::path cfg = writeConfig("zo", "[sim]\nruns = 3\n");
  const fs::path out = scratch("zo_out");
  const auto r = runApp("run " + cfg.string() + " --controller tube-zo --out " + out.string() +
                        " -q --no-figures");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("tube_zero_order: held. 0 of 3 runs crossed"), std::string::npos) << r.out;
  std::ifstream f(out / "summary.json");
  ASSERT_TRUE(f.good()) << r.out;
  const auto s = nlohmann::json::parse(f);
  EXPECT_FALSE(s.contains("tube"));
  EXPECT_FALSE(s.contains("ce"));
  EXPECT_EQ(s.at("settings").at("tube").at("mode"), "zero_order");
  const auto& t = s.at("tube_zero_order");
  EXPECT_EQ(t.at("violating_runs"), 0);
  EXPECT_EQ(t.at("tube_exits"), 0);
  const auto& costs = t.at("tracking_cost_per_run");
  ASSERT_EQ(costs.size(), 3u);
  for (const auto& c : costs) EXPECT_GT(c.get<double>(), 0.0);
  EXPECT_LE(t.at("tracking_cost").at("median").get<double>(),
            t.at("tracking_cost").at("max").get<double>());
  std::ifstream rep(out / "report.md");
  const std::string text((std::istreambuf_iterator<char>(rep)), {});
  EXPECT_NE(text.find("zero-order"), std::string::npos);
  // A bad mode name is refused, naming the flag's choices.
  const auto bad = runApp("run --controller tube-z --out " + out.string() + " -q");
  EXPECT_EQ(bad.status, 2) << bad.out;
}

}  // namespace
