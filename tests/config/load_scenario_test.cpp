#include "tubempc/config/load_scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "tubempc/core/error.hpp"

namespace tubempc {
namespace {

const std::string kExamples = std::string(TUBEMPC_SOURCE_DIR) + "/examples/";

// Dotted keys where a and b differ (exact comparison: the files spell the C++ defaults out
// in shortest round-trip form, so nothing may differ by even one ulp).
std::vector<std::string> differences(const ScenarioConfig& a, const ScenarioConfig& b) {
  std::vector<std::string> d;
  const auto cmp = [&d](const std::string& key, const auto& x, const auto& y) {
    if (!(x == y)) d.push_back(key);
  };
  const auto vec = [&d](const std::string& key, const VecX& x, const VecX& y) {
    if (x.size() != y.size() || !(x.array() == y.array()).all()) d.push_back(key);
  };
  const auto loop = [&](const std::string& p, const LoopConfig& x, const LoopConfig& y) {
    cmp(p + ".N", x.N, y.N);
    cmp(p + ".steps", x.steps, y.steps);
    cmp(p + ".dt", x.dt, y.dt);
    vec(p + ".R", x.Rdiag, y.Rdiag);
    cmp(p + ".period", x.period, y.period);
    cmp(p + ".delay", x.delay, y.delay);
    cmp(p + ".iterations", x.iterations, y.iterations);
    cmp(p + ".shift", x.shift, y.shift);
  };
  cmp("scenario", a.scenario, b.scenario);
  cmp("model.name", a.model.name, b.model.name);
  cmp("model.d0", a.model.d0, b.model.d0);
  cmp("model.d1", a.model.d1, b.model.d1);
  cmp("model.n0", a.model.n0, b.model.n0);
  cmp("model.kT", a.model.kT, b.model.kT);
  cmp("model.g", a.model.g, b.model.g);
  cmp("model.wall", a.model.wall, b.model.wall);
  cmp("model.tilt_limit", a.model.tiltLimit, b.model.tiltLimit);
  vec("model.Qw", a.model.Qw, b.model.Qw);
  vec("task.x0", a.task.x0, b.task.x0);
  vec("task.xref", a.task.xref, b.task.xref);
  vec("task.P", a.task.Pdiag, b.task.Pdiag);
  cmp("ce.enabled", a.ce.enabled, b.ce.enabled);
  loop("ce", a.ce.loop, b.ce.loop);
  cmp("ce.soft_weight", a.ce.softWeight, b.ce.softWeight);
  cmp("ce.terminal_lqr", a.ce.terminalLqr, b.ce.terminalLqr);
  const TubeConfig &t = a.tube, &u = b.tube;
  cmp("tube.enabled", t.enabled, u.enabled);
  loop("tube", t.loop, u.loop);
  cmp("tube.bounder", t.bounder, u.bounder);
  cmp("tube.eps", t.eps, u.eps);
  cmp("tube.w_lambda_kappa", t.wLambdaKappa, u.wLambdaKappa);
  cmp("tube.w_K", t.wK, u.wK);
  cmp("tube.lambda_min", t.lambdaMin, u.lambdaMin);
  cmp("tube.lambda_max", t.lambdaMax, u.lambdaMax);
  cmp("tube.kappa_min", t.kappaMin, u.kappaMin);
  cmp("tube.kappa_max", t.kappaMax, u.kappaMax);
  cmp("tube.K_max", t.Kmax, u.Kmax);
  cmp("tube.terminal_lqr", t.terminalLqr, u.terminalLqr);
  cmp("tube.lqr_state_weight", t.lqrStateWeight, u.lqrStateWeight);
  cmp("tube.lqr_input_weight", t.lqrInputWeight, u.lqrInputWeight);
  cmp("tube.certify_step", t.certifyStep, u.certifyStep);
  cmp("tube.K_step", t.Kstep, u.Kstep);
  cmp("tube.input_backoff", t.inputBackoff, u.inputBackoff);
  cmp("tube.state_backoff", t.stateBackoff, u.stateBackoff);
  cmp("tube.braking.enabled", t.braking.enabled, u.braking.enabled);
  vec("tube.braking.input", t.braking.input, u.braking.input);
  cmp("tube.braking.horizon", t.braking.horizon, u.braking.horizon);
  cmp("tube.braking.points", t.braking.points, u.braking.points);
  cmp("tube.braking.margin", t.braking.margin, u.braking.margin);
  cmp("sim.duration", a.sim.duration, b.sim.duration);
  cmp("sim.fine_period", a.sim.finePeriod, b.sim.finePeriod);
  cmp("sim.disturbance", a.sim.disturbance, b.sim.disturbance);
  cmp("sim.disturbance_hold", a.sim.disturbanceHold, b.sim.disturbanceHold);
  cmp("sim.disturbance_scale", a.sim.disturbanceScale, b.sim.disturbanceScale);
  cmp("sim.runs", a.sim.runs, b.sim.runs);
  cmp("sim.seed", a.sim.seed, b.sim.seed);
  cmp("sim.exit_tol", a.sim.exitTol, b.sim.exitTol);
  return d;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& k : v) s += k + " ";
  return s;
}

// The message parseScenario throws for `toml`, or "" if it accepts it.
std::string errorOf(const std::string& toml) {
  try {
    parseScenario(toml, "config.toml");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_ERROR(toml, expected)                                                        \
  do {                                                                                      \
    const std::string msg_ = errorOf(toml);                                                 \
    EXPECT_NE(msg_.find(expected), std::string::npos)                                       \
        << "toml:\n"                                                                        \
        << (toml) << "\nmessage: \"" << msg_ << "\"\nexpected to contain: \"" << (expected) \
        << "\"";                                                                            \
  } while (0)

std::string validateError(const ScenarioConfig& c) {
  try {
    validateScenario(c, "code");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(LoadScenario, ExampleFileIsTheStructDefault) {
  const ScenarioConfig c = loadScenario(kExamples + "quadrotor.toml");
  EXPECT_TRUE(differences(c, ScenarioConfig{}).empty()) << join(differences(c, ScenarioConfig{}));
}

TEST(LoadScenario, EmbeddedDefaultIsTheStructDefault) {
  const ScenarioConfig c = defaultScenario();
  EXPECT_TRUE(differences(c, ScenarioConfig{}).empty()) << join(differences(c, ScenarioConfig{}));
  EXPECT_NO_THROW(validateScenario(ScenarioConfig{}, "code"));
}

TEST(LoadScenario, EmptyFileGivesTheDefaults) {
  EXPECT_TRUE(differences(parseScenario("", "empty"), ScenarioConfig{}).empty());
}

TEST(LoadScenario, PaperExampleDiffersExactlyWhereStated) {
  const ScenarioConfig p = loadScenario(kExamples + "quadrotor-paper.toml");
  const std::vector<std::string> expected{"scenario", "tube.steps", "tube.iterations",
                                          "tube.terminal_lqr", "tube.braking.enabled"};
  EXPECT_EQ(differences(p, ScenarioConfig{}), expected) << join(differences(p, ScenarioConfig{}));
  EXPECT_EQ(p.scenario, "quadrotor-paper");
  EXPECT_EQ(p.tube.loop.iterations, 1);
  EXPECT_EQ(p.tube.loop.steps, 3);
  EXPECT_EQ(p.ce.loop.iterations, 1);
  EXPECT_FALSE(p.tube.terminalLqr);
  EXPECT_FALSE(p.tube.braking.enabled);
}

TEST(LoadScenario, ToTomlRoundTrips) {
  const ScenarioConfig d{};
  EXPECT_TRUE(differences(parseScenario(toToml(d), "echo"), d).empty());

  ScenarioConfig c;
  c.scenario = "my-run_2.b";
  c.model.d0 = 1.0 / 3.0;
  c.model.tiltLimit = 0.1 + 0.2;  // not the shortest decimal of itself
  c.model.Qw << 1e-300, 7.0, std::nextafter(0.25, 1.0);
  c.task.x0(0) = -1e10;
  c.task.xref(9) = 123456789.0;
  c.ce.enabled = false;
  c.ce.loop.shift = false;
  c.tube.loop.delay = 0.04;
  c.tube.loop.N = 17;
  c.tube.bounder = "printed";
  c.tube.braking.input << 0.1, -0.2, 0.0;
  c.tube.braking.points = 1;
  c.sim.disturbance = "none";
  c.sim.seed = (std::uint64_t{1} << 63) - 1;
  c.sim.exitTol = 0.0;
  const std::string text = toToml(c);
  const ScenarioConfig r = parseScenario(text, "echo");
  EXPECT_TRUE(differences(r, c).empty()) << join(differences(r, c)) << "\n" << text;
  EXPECT_EQ(toToml(r), text);
}

TEST(LoadScenario, OverridesOnlyTheKeysPresentAndAcceptsIntegersForFloats) {
  const ScenarioConfig c = parseScenario("[tube]\neps = 1\n[sim]\nruns = 3\nseed = 0\n", "t");
  EXPECT_EQ(c.tube.eps, 1.0);
  EXPECT_EQ(c.sim.runs, 3);
  EXPECT_EQ(c.sim.seed, 0u);
  ScenarioConfig expected;
  expected.tube.eps = 1.0;
  expected.sim.runs = 3;
  expected.sim.seed = 0;
  EXPECT_TRUE(differences(c, expected).empty()) << join(differences(c, expected));
}

TEST(LoadScenarioErrors, UnknownKey) {
  EXPECT_ERROR("[sim]\nrunz = 3\n", "config.toml: sim.runz: unknown key");
  EXPECT_ERROR("scenarios = \"x\"\n", "config.toml: scenarios: unknown key");
  EXPECT_ERROR("[tube.braking]\nhorizont = 3\n", "config.toml: tube.braking.horizont: unknown key");
}

TEST(LoadScenarioErrors, UnknownTable) {
  EXPECT_ERROR("[simulation]\nruns = 3\n", "config.toml: simulation: unknown table");
  EXPECT_ERROR("[tube.brake]\nenabled = false\n", "config.toml: tube.brake: unknown table");
  EXPECT_ERROR("[model.extra]\n", "config.toml: model.extra: unknown table");
}

TEST(LoadScenarioErrors, WrongType) {
  EXPECT_ERROR("[tube]\neps = \"small\"\n", "config.toml: tube.eps: expected a number");
  EXPECT_ERROR("[ce]\nenabled = 1\n", "config.toml: ce.enabled: expected a boolean");
  EXPECT_ERROR("scenario = 3\n", "config.toml: scenario: expected a string");
  EXPECT_ERROR("model = 3\n", "config.toml: model: expected a table");
  EXPECT_ERROR("[task]\nx0 = [0, 2, 0]\n", "config.toml: task.x0: expected an array of 10 numbers");
  EXPECT_ERROR("[task]\nx0 = 0\n", "config.toml: task.x0: expected an array of 10 numbers");
  EXPECT_ERROR("[task]\nx0 = [0, 2, 0, 0, 0, 0, 0, 0, 0, \"0\"]\n",
               "config.toml: task.x0: expected an array of 10 numbers");
  EXPECT_ERROR("[model]\nQw = [0.1, 0.1]\n",
               "config.toml: model.Qw: expected an array of 3 numbers");
}

TEST(LoadScenarioErrors, FloatForInteger) {
  EXPECT_ERROR("[sim]\nruns = 2.0\n", "config.toml: sim.runs: expected an integer (got 2.0)");
  EXPECT_ERROR("[tube]\nN = 3.5\n", "config.toml: tube.N: expected an integer");
  EXPECT_ERROR("[tube.braking]\npoints = 1e1\n", "config.toml: tube.braking.points: expected an");
  EXPECT_ERROR("[sim]\nseed = 1.0\n", "config.toml: sim.seed: expected an integer");
  EXPECT_ERROR("[sim]\nruns = 3000000000\n", "config.toml: sim.runs: integer out of range");
}

TEST(LoadScenarioErrors, OutOfRange) {
  EXPECT_ERROR("[tube]\neps = -1\n", "config.toml: tube.eps: must be > 0 (got -1)");
  EXPECT_ERROR("[model]\ng = 0\n", "config.toml: model.g: must be > 0");
  EXPECT_ERROR("[model]\ntilt_limit = 1.6\n", "config.toml: model.tilt_limit: must be < pi/2");
  EXPECT_ERROR("[ce]\nN = 0\n", "config.toml: ce.N: must be >= 1 (got 0)");
  EXPECT_ERROR("[tube]\nlambda_min = 200\n", "config.toml: tube.lambda_min: must be <=");
  EXPECT_ERROR("[tube]\nkappa_min = 0\n", "config.toml: tube.kappa_min: must be > 0");
  EXPECT_ERROR("[tube]\nw_K = -1e-3\n", "config.toml: tube.w_K: must be >= 0");
  EXPECT_ERROR("[tube]\nbounder = \"box\"\n", "config.toml: tube.bounder: must be one of");
  EXPECT_ERROR("[tube]\ndt = 0.2005\n", "config.toml: tube.dt: must be an integer multiple of");
  EXPECT_ERROR("[tube.braking]\npoints = 0\n", "config.toml: tube.braking.points: must be >= 1");
  EXPECT_ERROR("[sim]\nseed = -1\n", "config.toml: sim.seed: must be >= 0 (got -1)");
  EXPECT_ERROR("[sim]\nduration = 0.1\n", "config.toml: sim.duration: must be >= ce.period");
  EXPECT_ERROR("[sim]\ndisturbance = \"gusty\"\n", "config.toml: sim.disturbance: must be one of");
  EXPECT_ERROR("[sim]\nexit_tol = nan\n", "config.toml: sim.exit_tol: must be a finite number");
  EXPECT_ERROR("[model]\nname = \"car\"\n", "config.toml: model.name: must be one of");
  EXPECT_ERROR("[task]\nP = [1, 1, 1, -1, 0, 0, 0, 0, 0, 0]\n", "config.toml: task.P[3]: must be");
  EXPECT_ERROR("[ce]\nenabled = false\n[tube]\nenabled = false\n",
               "config.toml: ce.enabled: at least one of ce.enabled and tube.enabled");
  EXPECT_ERROR("scenario = \"../up\"\n", "config.toml: scenario: must be");
}

TEST(LoadScenarioErrors, QwNotPositive) {
  EXPECT_ERROR("[model]\nQw = [0.01, 0.0, 0.25]\n",
               "config.toml: model.Qw[1]: must be > 0 (Q_w must be positive definite)");
  EXPECT_ERROR("[model]\nQw = [-0.01, 0.09, 0.25]\n", "config.toml: model.Qw[0]: must be > 0");
}

TEST(LoadScenarioErrors, BrakingInputOutsideTheInputBox) {
  EXPECT_ERROR("[tube.braking]\ninput = [-0.4, 0, 10]\n",
               "config.toml: tube.braking.input[0]: outside the input box");
  EXPECT_ERROR("[tube.braking]\ninput = [0, 0, 20]\n",
               "config.toml: tube.braking.input[2]: outside the input box");
  // The box follows the model: a larger tilt limit admits the same input.
  EXPECT_EQ(errorOf("[model]\ntilt_limit = 0.5\n[tube.braking]\ninput = [-0.4, 0, 10]\n"), "");
}

TEST(LoadScenarioErrors, InitialStateViolatesTheWall) {
  EXPECT_ERROR("[task]\nx0 = [5, 2, 0, 0, 0, 0, 0, 0, 0, 0]\n",
               "config.toml: task.x0: the initial state violates the state constraint x1 <= wall");
  EXPECT_ERROR("[model]\nwall = 2.5\n", "config.toml: task.xref: the target state violates");
}

TEST(LoadScenarioErrors, PeriodNotAMultipleOfTheFinePeriod) {
  EXPECT_ERROR("[ce]\nperiod = 0.20001\n",
               "config.toml: ce.period: must be an integer multiple of sim.fine_period");
  EXPECT_ERROR("[sim]\nfine_period = 3e-5\n",
               "config.toml: ce.period: must be an integer multiple of sim.fine_period");
  EXPECT_ERROR("[tube]\ndelay = 0.00001\n",
               "config.toml: tube.delay: must be an integer multiple of sim.fine_period");
  // Floating-point quotients such as 0.05 / 2e-5 = 2499.9999999999995 are multiples.
  EXPECT_EQ(errorOf("[ce]\nperiod = 0.05\ndelay = 0.01\n[tube]\nperiod = 0.1\n"), "");
}

TEST(LoadScenarioErrors, DelayNotBelowThePeriod) {
  EXPECT_ERROR("[tube]\ndelay = 0.2\n", "config.toml: tube.delay: must be < tube.period");
  EXPECT_ERROR("[ce]\ndelay = -0.02\n", "config.toml: ce.delay: must be >= 0");
}

TEST(LoadScenarioErrors, SyntaxErrorNamesTheLine) {
  const std::string msg = errorOf("scenario = \"a\"\n[model]\nd0 = = 3\n");
  EXPECT_EQ(msg.rfind("config.toml: line 3: ", 0), 0u) << msg;
  EXPECT_GT(msg.size(), std::string("config.toml: line 3: ").size()) << msg;
  EXPECT_ERROR("[sim]\nruns = 1\nruns = 2\n", "config.toml: line 3: ");  // duplicate key
}

TEST(LoadScenarioErrors, ValidateChecksStructsBuiltInCode) {
  ScenarioConfig c;
  c.tube.eps = std::nan("");
  EXPECT_NE(validateError(c).find("code: tube.eps: must be a finite number"), std::string::npos)
      << validateError(c);
  c = ScenarioConfig{};
  c.task.x0.resize(3);
  EXPECT_NE(validateError(c).find("code: task.x0: expected 10 entries"), std::string::npos)
      << validateError(c);
  c = ScenarioConfig{};
  c.sim.seed = ~std::uint64_t{0};
  EXPECT_NE(validateError(c).find("code: sim.seed: must be < 2^63"), std::string::npos)
      << validateError(c);
}

TEST(LoadScenarioErrors, UnreadableFileNamesThePath) {
  const std::string path = "/nonexistent-dir/none.toml";
  try {
    loadScenario(path);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace tubempc
