#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "quadrotor/bounder.hpp"
#include "test_util.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/scenario/scenario.hpp"
#include "tubempc/tube/invariant_set.hpp"

using tubempc::testing::runApp;

TEST(BenchCommand, PrintsTheDocumentedJson) {
  const auto c = runApp("bench --ce-rtis 30 --tube-rtis 4 --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  // The paper's settings and the shipped ones (the default scenario), in the same shape.
  for (const char* ctl : {"ce", "tube", "ce_shipped", "tube_shipped", "tube_zero_order"}) {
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
    for (const char* k : {"integration", "condensing", "qp"})
      EXPECT_GE(r.at("phases_p99_us").at(k).get<double>(), r.at("phases_us").at(k).get<double>())
          << ctl << " " << k;
    EXPECT_LE(r.at("rti_us").at("median").get<double>(), r.at("rti_us").at("max").get<double>());
  }
  EXPECT_EQ(j.at("ce").at("rtis"), 30);
  EXPECT_EQ(j.at("tube").at("rtis"), 4);
  // The paper's OCPs become infeasible on the way (method 8.4: the CE one from t = 1.4 s, 7
  // samples): their rows time each flight up to its first failed RTI and restart from x0, so
  // every timed RTI is ok, and every flight but the last ended infeasible.
  for (const char* ctl : {"ce", "tube"}) {
    const auto& r = j.at(ctl);
    EXPECT_EQ(r.at("rti_status").value("ok", 0), r.at("rtis").get<int>()) << ctl;
    EXPECT_EQ(r.at("infeasible_ends").get<int>(), r.at("flights").get<int>() - 1) << ctl;
    EXPECT_TRUE(r.at("settings").at("restart_on_failure").get<bool>()) << ctl;
  }
  EXPECT_GE(j.at("ce").at("flights").get<int>(), 3);  // 30 RTIs, at most 8 per flight
  EXPECT_EQ(j.at("tube_shipped").at("flights"), 1);
  EXPECT_EQ(j.at("tube_shipped").at("infeasible_ends"), 0);
  EXPECT_EQ(j.at("ce_shipped").at("rtis"), 30);
  EXPECT_EQ(j.at("tube_shipped").at("rtis"), 4);
  // The zero-order mode of the shipped settings: the same keys as the full mode's row, the
  // centre problem's RTIs, all of them ok.
  const auto& zo = j.at("tube_zero_order");
  for (const auto& [k, v] : j.at("tube_shipped").items()) EXPECT_TRUE(zo.contains(k)) << k;
  EXPECT_EQ(zo.at("rtis"), 4);
  EXPECT_EQ(zo.at("rti_status").value("ok", 0), 4) << zo.at("rti_status").dump();
  EXPECT_EQ(zo.at("settings").at("steps"), 6);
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
  EXPECT_EQ(j.at("model"), "quadrotor");
  EXPECT_EQ(j.at("paper_us").at("tube_rti"), 81600);
}

// Every registered model is benchmarked from its scenario file: the shipped rows, sized by the
// model, and the model named in the output.
TEST(BenchCommand, EveryModelIsBenchmarkedFromItsScenarioFile) {
  const std::string models = std::string(TUBEMPC_SOURCE_DIR) + "/models/";
  for (const std::string& m : tubempc::testing::modelsWithScenarioFiles()) {
    const auto c =
        runApp("bench --ce-rtis 10 --tube-rtis 6 --json " + models + m + "/scenario.toml");
    ASSERT_EQ(c.status, 0) << m << ": " << c.out;
    const auto j = nlohmann::json::parse(c.out);
    EXPECT_EQ(j.at("model"), m);
    EXPECT_FALSE(j.contains("ce")) << m;  // the paper's rows are the quadrotor's
    EXPECT_FALSE(j.contains("paper_us")) << m;
    EXPECT_EQ(j.at("ce_shipped").at("rtis"), 10) << m;
    EXPECT_EQ(j.at("tube_shipped").at("rtis"), 6) << m;
    EXPECT_EQ(j.at("ce_shipped").at("failed_rtis"), 0) << m;
    // The tube row runs the controller of `tubempc run`: its trust region may reject a step
    // (then retried, and counted as that RTI's status), nothing else may fail. Driven as a raw
    // RTI without the controller's references, the CSTR's failed with "integration failed"
    // from its third RTI on: the status counts are what showed it. The chemostat's first sample
    // rejects three steps before its trust region is small enough.
    const auto& st = j.at("tube_shipped").at("rti_status");
    EXPECT_GE(st.value("ok", 0), 3) << m << " " << st.dump();
    EXPECT_EQ(st.value("ok", 0) + st.value("step rejected", 0), 6) << m << " " << st.dump();
    EXPECT_GT(j.at("tube_shipped").at("rti_us").at("median").get<double>(), 0.0) << m;
    // Every shipped scenario allows the zero-order mode (terminal set none or backup).
    ASSERT_TRUE(j.contains("tube_zero_order")) << m;
    const auto& zs = j.at("tube_zero_order").at("rti_status");
    EXPECT_EQ(zs.value("ok", 0), 6) << m << " " << zs.dump();
  }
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
  EXPECT_EQ(j.at("model"), "quadrotor");
  EXPECT_TRUE(j.at("pass").get<bool>());
}

// Every other model is validated from its scenario file: its shipped certainty-equivalent and
// tube problems (gains frozen), our SQP against Ipopt. Models without paper settings refuse
// `--settings paper` with a message.
TEST(ValidateCommand, EveryModelsShippedProblemsAgreeWithIpopt) {
  const std::string models = std::string(TUBEMPC_SOURCE_DIR) + "/models/";
  for (const std::string& m : tubempc::testing::modelsWithScenarioFiles()) {
    const auto c = runApp("validate --settings shipped --json " + models + m + "/scenario.toml");
    ASSERT_EQ(c.status, 0) << m << ": " << c.out;
    const auto j = nlohmann::json::parse(c.out);
    EXPECT_EQ(j.at("model"), m);
    for (const char* b : {"ce_shipped", "tube_shipped"}) {
      EXPECT_LT(j.at(b).at("rel_cost_diff").get<double>(), 1e-5) << m << " " << b;
      EXPECT_LT(j.at(b).at("sqp_violation").get<double>(), 1e-6) << m << " " << b;
      EXPECT_LT(j.at(b).at("ipopt_violation").get<double>(), 1e-6) << m << " " << b;
    }
    EXPECT_FALSE(j.contains("ce")) << m;
    EXPECT_TRUE(j.at("pass").get<bool>()) << m;
  }
  const auto paper = runApp("validate --settings paper " + models + "pendulum/scenario.toml");
  EXPECT_EQ(paper.status, 2) << paper.out;
  EXPECT_NE(paper.out.find("no paper settings"), std::string::npos) << paper.out;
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

// Hostile arguments and configurations of every command end with exit status 2 and a message
// naming the offending key or flag, before any computation (each case takes milliseconds).
TEST(HostileInput, EveryCommandExitsWithStatus2NamingTheKey) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir()) / "tubempc_hostile";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto config = [&](const std::string& name, const std::string& toml) {
    std::ofstream(dir / name) << toml;
    return (dir / name).string();
  };
  std::ofstream(dir / "file") << "x";
  const std::string out = " -q --no-figures --out " + (dir / "out").string();
  const struct {
    std::string args, message;
  } cases[] = {
      {"run " + dir.string() + out, "is a directory, not a scenario file"},
      {"run /dev/null" + out, "/dev/null: not a regular file"},
      {"run --runs 100000000" + out, "--runs"},
      {"run --runs 0" + out, "--runs"},
      {"run --jobs 0" + out, "--jobs"},
      {"run --jobs 10000" + out, "--jobs"},
      {"run --seed -1" + out, "--seed"},
      {"run -q --no-figures --out " + (dir / "file").string(), "exists and is not a directory"},
      {"run -q --no-figures --out " + (dir / "file" / "sub").string(), "is not a directory"},
      {"run " + config("hold.toml", "[sim]\ndisturbance_hold = 1e-20\n") + out,
       "sim.disturbance_hold: must be >= sim.fine_period"},
      {"run " + config("n.toml", "[tube]\nN = 8\n") + out, "tube.N: must be <= ce.N = 6"},
      {"run " + config("step.toml", "[tube]\ncertify_step = 2e-7\n") + out,
       "tube.certify_step: the run would need about"},
      {"run " + config("nan.toml", "[tube]\neps = nan\n") + out, "tube.eps: must be a finite"},
      {"run " + config("vec.toml", "[task]\nP = [1, 2]\n") + out, "task.P: expected an array"},
      // Fits with one worker, not with 256: the run checks again with its worker count.
      {"run " + config("cs.toml", "[tube]\ncertify_step = 1e-5\n") + " --jobs 256" + out,
       "tube.certify_step: the run would need about"},
      {"realtime --duration nan", "--duration must be in (0, 600]"},
      {"realtime " + dir.string(), "is a directory"},
      {"bench --seed -1", "--seed"},
      {"bench --ce-rtis 100000000", "--ce-rtis"},
      {"tube-check --disturbance-hold 1e-20", "disturbance-hold must be >= fine-step"},
      {"tube-check --steps 100000000", "steps must be <= 1000"},
  };
  for (const auto& c : cases) {
    const auto r = tubempc::testing::runApp(c.args);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << ": " << r.out;
  }
  EXPECT_FALSE(fs::exists(dir / "out")) << "something was written";
  fs::remove_all(dir);
}

// `tubempc invariant --json`: the documented keys, and the set re-checked from the printed
// numbers alone (Q_ref, K_ref, u_ref, lambda, kappa) with the library's double-precision check.
TEST(InvariantCommand, PrintsAVerifiedSetThatTheJsonAloneConfirms) {
  if (!tubempc::haveSdpSolver()) GTEST_SKIP() << "built without DSDP";
  const auto c = runApp("invariant --json --grid 3 --starts 4");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  for (const char* k : {"trace", "max_eig_phi", "input_margin_min", "lambda", "kappa"})
    EXPECT_TRUE(j.at(k).is_number()) << k;
  EXPECT_LE(j.at("max_eig_phi").get<double>(), 0.0);
  EXPECT_GE(j.at("input_margin_min").get<double>(), 0.0);
  EXPECT_LE(j.at("sim_max_ratio").get<double>(), 1.0 + 1e-6);
  EXPECT_TRUE(j.at("held").get<bool>());
  using namespace tubempc;
  Mat<10, 10> Q;
  Mat<3, 10> K;
  Vec<10> x;
  Vec<3> u;
  for (int r = 0; r < 10; ++r) {
    x(r) = j.at("x_ref").at(r).get<double>();
    for (int col = 0; col < 10; ++col) Q(r, col) = j.at("Q_ref").at(r).at(col).get<double>();
  }
  for (int r = 0; r < 3; ++r) {
    u(r) = j.at("u_ref").at(r).get<double>();
    for (int col = 0; col < 10; ++col) K(r, col) = j.at("K_ref").at(r).at(col).get<double>();
  }
  EXPECT_NEAR(Q.trace(), j.at("trace").get<double>(), 1e-9);
  const Quadrotor m;
  const InvariantCheck chk =
      checkInvariantSet(m, QuadrotorBounder(m), x, u, Q, K, j.at("lambda").get<double>(),
                        j.at("kappa").get<double>());
  EXPECT_TRUE(chk.ok());
  // JSON prints shortest round-trip doubles: the re-check sees the same numbers.
  EXPECT_DOUBLE_EQ(chk.maxEigPhi, j.at("max_eig_phi").get<double>());
}

// The model seam (docs/models.md): `invariant` and `tube-check` take any registered model's
// scenario file, with its automatic bounder; a bounder the model does not have is bad input.
TEST(ModelCommands, InvariantAndTubeCheckRunOnEveryModelsScenario) {
  const std::string models = std::string(TUBEMPC_SOURCE_DIR) + "/models/";
  if (tubempc::haveSdpSolver()) {
    const auto c =
        runApp("invariant --json --grid 3 --starts 4 " + models + "pendulum/scenario.toml");
    ASSERT_EQ(c.status, 0) << c.out;
    const auto j = nlohmann::json::parse(c.out);
    EXPECT_EQ(j.at("model"), "pendulum");
    EXPECT_EQ(j.at("x_ref").size(), 2u);
    EXPECT_LE(j.at("max_eig_phi").get<double>(), 0.0);
    EXPECT_LE(j.at("sim_excess_extrapolated").get<double>(), 1e-6);
    EXPECT_LE(j.at("sim_max_ratio_half_step").get<double>(),
              j.at("sim_max_ratio").get<double>() + 1e-12);
    EXPECT_TRUE(j.at("held").get<bool>());
  }
  for (const std::string& m : tubempc::testing::modelsWithScenarioFiles()) {
    const auto c = runApp("tube-check --json --runs 6 " + models + m + "/scenario.toml");
    ASSERT_EQ(c.status, 0) << m << ": " << c.out;
    const auto j = nlohmann::json::parse(c.out);
    EXPECT_EQ(j.at("bounder"), "auto") << m;
    EXPECT_LE(j.at("max_tube_ratio").get<double>(), 1.0 + 1e-6) << m;
    EXPECT_TRUE(j.at("held").get<bool>()) << m;
    // The start tube is the scenario's size unless --eps says otherwise.
    EXPECT_EQ(j.at("eps").get<double>(), tubempc::findModel(m).defaults().tube.eps) << m;
  }
  const auto eps = runApp("tube-check --json --runs 1 --eps 2e-4 " + models + "cstr/scenario.toml");
  ASSERT_EQ(eps.status, 0) << eps.out;
  EXPECT_EQ(nlohmann::json::parse(eps.out).at("eps").get<double>(), 2e-4);
  const auto bad = runApp("tube-check --bounder trace " + models + "cstr/scenario.toml");
  EXPECT_EQ(bad.status, 2) << bad.out;
  EXPECT_NE(bad.out.find("model cstr has the bounders \"auto\""), std::string::npos) << bad.out;
}

TEST(InvariantCommand, ATargetThatIsNoEquilibriumFailsAndBadInputExits2) {
  if (!tubempc::haveSdpSolver()) GTEST_SKIP() << "built without DSDP";
  const auto dir = std::filesystem::temp_directory_path() / "tubempc_invariant_test";
  std::filesystem::create_directories(dir);
  // Without the terminal ingredients that need an equilibrium (the config check rejects it
  // otherwise, with status 2), the invariant set is what says so.
  std::ofstream(dir / "moving.toml")
      << "[task]\nxref = [3, 3, 10, 1, 0, 0, 0, 0, 0, 0]\n[tube]\nterminal_lqr = false\n"
         "[tube.braking]\nenabled = false\n";
  const auto c = runApp("invariant --json " + (dir / "moving.toml").string());
  EXPECT_EQ(c.status, 1) << c.out;
  EXPECT_NE(c.out.find("not an equilibrium"), std::string::npos) << c.out;
  EXPECT_EQ(runApp("invariant " + (dir / "missing.toml").string()).status, 2);
  EXPECT_EQ(runApp("invariant --grid 1").status, 2);
  std::filesystem::remove_all(dir);
}

// `tubempc models` lists every registered model with its sizes and summary line.
TEST(ModelsCommand, ListsEveryRegisteredModel) {
  const auto c = runApp("models");
  ASSERT_EQ(c.status, 0) << c.out;
  for (const tubempc::ModelEntry* m : tubempc::registeredModels())
    EXPECT_NE(c.out.find(std::string(m->name) + " (nx " + std::to_string(m->nx) + ", nu "),
              std::string::npos)
        << c.out;
  EXPECT_NE(c.out.find("quadrotor (nx 10, nu 3, nw 3): the paper's quadrotor"), std::string::npos);
}
