#include "tubempc/compose/load_scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "quadrotor/quadrotor.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/config_keys.hpp"
#include "tubempc/scenario/key_table.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/memory_estimate.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc {
namespace {

// The embedded default scenario's model's defaults (the quadrotor's): what a file without
// [model] starts from.
ScenarioConfig defaults() { return findModel(kDefaultModel).defaults(); }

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
  const QuadrotorParams& qa = modelParams<QuadrotorParams>(a.model);
  const QuadrotorParams& qb = modelParams<QuadrotorParams>(b.model);
  cmp("model.d0", qa.d0, qb.d0);
  cmp("model.d1", qa.d1, qb.d1);
  cmp("model.n0", qa.n0, qb.n0);
  cmp("model.kT", qa.kT, qb.kT);
  cmp("model.g", qa.g, qb.g);
  cmp("model.wall", qa.wall, qb.wall);
  cmp("model.tilt_limit", qa.tiltLimit, qb.tiltLimit);
  vec("model.Qw", qa.Qw, qb.Qw);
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
  cmp("sim.max_hold", a.sim.maxHold, b.sim.maxHold);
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

TEST(LoadScenario, ExampleFileIsTheDefaultModelsDefaults) {
  const ScenarioConfig c = loadScenario(kExamples + "quadrotor.toml");
  EXPECT_TRUE(differences(c, defaults()).empty()) << join(differences(c, defaults()));
}

TEST(LoadScenario, EmbeddedDefaultIsTheDefaultModelsDefaults) {
  const ScenarioConfig c = defaultScenario();
  EXPECT_TRUE(differences(c, defaults()).empty()) << join(differences(c, defaults()));
  EXPECT_NO_THROW(validateScenario(defaults(), "code"));
}

// The keys held as enums (scenario.hpp): each reads every one of its names and writes it back
// as read, and refuses any other string with the list of its names.
TEST(LoadScenario, ChoiceKeysReadEveryNameAndRefuseOthers) {
  int choices = 0;
  const ScenarioConfig d = findModel(kDefaultModel).defaults();
  for (const keys::Table& t : keys::definitions(kDefaultModel))
    for (const keys::Key& k : t.keys) {
      const keys::ConstField f = k.field.get(d);
      const auto* c = std::get_if<keys::ConstChoice>(&f);
      if (!c) continue;
      ++choices;
      const std::string key =
          (t.name.empty() ? "" : std::string(t.name) + ".") + std::string(k.name);
      const std::string head = t.name.empty() ? "" : "[" + std::string(t.name) + "]\n";
      std::string list;
      for (std::string_view name : c->names) {
        SCOPED_TRACE(key + " = " + std::string(name));
        const std::string line = std::string(k.name) + " = \"" + std::string(name) + "\"";
        ScenarioConfig read;
        try {
          read = keys::readKeys(head + line + "\n", "x");
        } catch (const InvalidInput& e) {
          ADD_FAILURE() << e.what();
          continue;
        }
        const keys::ConstField back = k.field.get(read);
        EXPECT_EQ(std::get<keys::ConstChoice>(back).name(), name);
        EXPECT_NE(toToml(read).find("\n" + line + "\n"), std::string::npos);
        list += (list.empty() ? "\"" : ", \"") + std::string(name) + "\"";
      }
      try {
        keys::readKeys(head + std::string(k.name) + " = \"maybe\"\n", "x");
        ADD_FAILURE() << key << " accepted \"maybe\"";
      } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("x: " + key + ": must be one of " + list +
                                             " (got \"maybe\")"),
                  std::string::npos)
            << e.what();
      }
    }
  // handover, mode, zero_order_multipliers, terminal_set, terminal_set_size, disturbance
  EXPECT_EQ(choices, 6);
}

// The struct itself names no model: its model-sized arrays are empty, and a scenario built from
// it alone is refused for want of a model, not run with another model's numbers.
TEST(LoadScenario, TheStructNamesNoModel) {
  const ScenarioConfig bare;
  EXPECT_TRUE(bare.model.name.empty());
  EXPECT_EQ(bare.task.x0.size(), 0);
  EXPECT_EQ(bare.tube.loop.Rdiag.size(), 0);
  EXPECT_EQ(bare.tube.braking.input.size(), 0);
  EXPECT_EQ(bare.tube.terminalSetRadiusScale.size(), 0);
  EXPECT_NE(validateError(bare).find("code: "), std::string::npos) << validateError(bare);
  EXPECT_NE(validateError(bare).find("model"), std::string::npos) << validateError(bare);
}

TEST(LoadScenario, EmptyFileGivesTheDefaults) {
  EXPECT_TRUE(differences(parseScenario("", "empty"), defaults()).empty());
}

TEST(LoadScenario, PaperExampleDiffersExactlyWhereStated) {
  const ScenarioConfig p = loadScenario(kExamples + "quadrotor-paper.toml");
  const std::vector<std::string> expected{"scenario",          "tube.steps",
                                          "tube.delay",        "tube.iterations",
                                          "tube.terminal_lqr", "tube.braking.enabled"};
  EXPECT_EQ(differences(p, defaults()), expected) << join(differences(p, defaults()));
  EXPECT_EQ(p.scenario, "quadrotor-paper");
  EXPECT_EQ(p.tube.loop.iterations, 1);
  EXPECT_EQ(p.tube.loop.steps, 3);
  EXPECT_EQ(p.ce.loop.iterations, 1);
  EXPECT_FALSE(p.tube.terminalLqr);
  EXPECT_FALSE(p.tube.braking.enabled);
}

TEST(LoadScenario, ToTomlRoundTrips) {
  const ScenarioConfig d = defaults();
  EXPECT_TRUE(differences(parseScenario(toToml(d), "echo"), d).empty());

  ScenarioConfig c = defaults();
  c.scenario = "my-run_2.b";
  QuadrotorParams qp;
  qp.d0 = 1.0 / 3.0;
  qp.tiltLimit = 0.1 + 0.2;  // not the shortest decimal of itself
  qp.Qw << 1e-300, 7.0, std::nextafter(0.25, 1.0);
  c.model.params = qp;
  c.task.x0(0) = -1e6;  // the bound on state entries
  c.task.xref(9) = 123456.789;
  c.tube.terminalLqr = false;  // xref is no equilibrium now
  c.tube.braking.enabled = false;
  c.ce.enabled = false;
  c.ce.loop.shift = false;
  c.tube.loop.delay = 0.04;
  c.tube.loop.N = 17;
  c.ce.loop.N = 17;  // tube.N <= ce.N
  c.tube.bounder = "printed";
  c.tube.braking.input << 0.1, -0.2, 0.0;
  c.tube.braking.points = 1;
  c.sim.disturbance = SimDisturbance::None;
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
  ScenarioConfig expected = defaults();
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
  EXPECT_ERROR("[tube]\nbounder = \"box\"\n",
               "config.toml: tube.bounder: model quadrotor has the bounders \"auto\", \"trace\", "
               "\"volume\", \"printed\" (got \"box\")");
  EXPECT_ERROR("[tube]\ndt = 0.2005\n", "config.toml: tube.dt: must be an integer multiple of");
  EXPECT_ERROR("[tube.braking]\npoints = 0\n", "config.toml: tube.braking.points: must be >= 1");
  EXPECT_ERROR("[sim]\nseed = -1\n", "config.toml: sim.seed: must be >= 0 (got -1)");
  EXPECT_ERROR("[sim]\nduration = 0.1\n", "config.toml: sim.duration: must be >= ce.period");
  EXPECT_ERROR("[sim]\ndisturbance = \"gusty\"\n", "config.toml: sim.disturbance: must be one of");
  EXPECT_ERROR("[sim]\nexit_tol = nan\n", "config.toml: sim.exit_tol: must be a finite number");
  // The list is every registered model, in folder order (a new model's folder adds itself).
  std::string available;
  for (const ModelEntry* e : registeredModels())
    available += (available.empty() ? "" : ", ") + std::string(e->name);
  EXPECT_NE(available.find("cstr, pendulum, pvtol, quadrotor, quadtank"), std::string::npos);
  EXPECT_ERROR("[model]\nname = \"car\"\n",
               "config.toml: model.name: unknown model 'car' (available: " + available + ")");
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
               "config.toml: task.x0: the initial state violates the state constraint p_x <= 4");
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
  ScenarioConfig c = defaults();
  c.tube.eps = std::nan("");
  EXPECT_NE(validateError(c).find("code: tube.eps: must be a finite number"), std::string::npos)
      << validateError(c);
  c = defaults();
  c.task.x0.resize(3);
  EXPECT_NE(validateError(c).find("code: task.x0: expected 10 entries"), std::string::npos)
      << validateError(c);
  c = defaults();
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

TEST(LoadScenarioErrors, DirectoryDeviceAndHugeFilesAreNotScenarios) {
  auto message = [](const std::string& path) {
    try {
      loadScenario(path);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string dir = ::testing::TempDir();
  EXPECT_NE(message(dir).find(dir + ": is a directory"), std::string::npos) << message(dir);
  EXPECT_NE(message("/dev/null").find("/dev/null: not a regular file"), std::string::npos);
  EXPECT_NE(message("/nonexistent-dir/x.toml").find(": no such file"), std::string::npos);
  const std::string big = dir + "/tubempc_big.toml";
  {
    std::ofstream f(big);
    const std::string comment = "# " + std::string(1000, 'x') + "\n";
    for (long n = 0; n <= limits::kMaxConfigBytes / 1000; ++n) f << comment;
  }
  EXPECT_NE(message(big).find(big + ": larger than"), std::string::npos) << message(big);
  std::filesystem::remove(big);
}

// The keys that size loops or memory have upper limits, each named in its message.
TEST(LoadScenarioErrors, UpperLimitsOfTheSizingKeys) {
  EXPECT_ERROR("[ce]\nN = 1001\n", "config.toml: ce.N: must be <= 1000 (got 1001)");
  EXPECT_ERROR("[tube]\nsteps = 1001\n", "config.toml: tube.steps: must be <= 1000");
  EXPECT_ERROR("[tube]\niterations = 17\n", "config.toml: tube.iterations: must be <= 16");
  EXPECT_ERROR("[ce]\niterations = 100\n", "config.toml: ce.iterations: must be <= 16");
  EXPECT_ERROR("[tube.braking]\npoints = 10001\n", "config.toml: tube.braking.points: must be <=");
  EXPECT_ERROR("[tube.braking]\nhorizon = 1e9\n",
               "config.toml: tube.braking.horizon: must be <= 100 (got 1e+09)");
  EXPECT_ERROR("[tube.braking]\nhorizon = inf\n", "tube.braking.horizon: must be a finite");
  EXPECT_ERROR("[sim]\nruns = 100000000\n", "config.toml: sim.runs: must be <= 1000000");
  EXPECT_ERROR("[tube]\ncertify_step = 1e-20\n",
               "config.toml: tube.certify_step: tube.dt / tube.certify_step must be <= 1000000");
  EXPECT_ERROR(
      "[sim]\nduration = 1e7\n",
      "config.toml: sim.duration: sim.duration / sim.fine_period must be <= 100000000 fine "
      "steps per run (got 5e+11)");
  EXPECT_ERROR("[sim]\nfine_period = 1e-14\n", "config.toml: sim.fine_period: sim.duration /");
  // The disturbance changes at most once per fine step (a hold of 1e-20 s used to spin).
  EXPECT_ERROR("[sim]\ndisturbance_hold = 1e-20\n",
               "config.toml: sim.disturbance_hold: must be >= sim.fine_period = 2e-05");
  EXPECT_EQ(errorOf("[sim]\ndisturbance_hold = 2e-5\n"), "");
  // The longest hold the guarantee covers cannot be shorter than the low level's period.
  EXPECT_ERROR("[sim]\nmax_hold = 1e-5\n",
               "config.toml: sim.max_hold: must be >= sim.fine_period = 2e-05");
  EXPECT_EQ(errorOf("[sim]\nmax_hold = 2e-5\n"), "");
}

TEST(LoadScenarioErrors, TubeHorizonNeedsEnoughCertaintyEquivalentControls) {
  EXPECT_ERROR("[tube]\nN = 8\n", "config.toml: tube.N: must be <= ce.N = 6");
  EXPECT_EQ(errorOf("[ce]\nN = 8\n[tube]\nN = 8\n"), "");
}

TEST(LoadScenarioErrors, TerminalIngredientsNeedAnEquilibriumTarget) {
  const std::string moving = "[task]\nxref = [3, 3, 10, 1, 0, 0, 0, 0, 0, 0]\n";
  EXPECT_ERROR(moving, "config.toml: task.xref: not an equilibrium of the model");
  EXPECT_ERROR(moving, "has entry 0 = 1");  // x1' = x4
  EXPECT_ERROR("[task]\nxref = [3, 3, 10, 0, 0, 0, 0.1, 0, 0, 0]\n[tube]\nterminal_lqr = false\n",
               "task.xref: not an equilibrium");
  // Without terminal ingredients nothing linearises at xref.
  EXPECT_EQ(errorOf(moving + "[tube]\nterminal_lqr = false\n[tube.braking]\nenabled = false\n"),
            "");
}

TEST(LoadScenarioErrors, ModelAndStartMustBeInsideTheModelsDomain) {
  EXPECT_ERROR("[model]\nkT = 0.4\n", "config.toml: model.kT: must be > 0.5, for a hover thrust");
  EXPECT_ERROR("[task]\nx0 = [0, 2, 0, 0, 0, 0, 1.6, 0, 0, 0]\n",
               "config.toml: task.x0[6]: an angle must be inside (-pi/2, pi/2)");
  EXPECT_ERROR("[task]\nx0 = [0, 2, 0, 0, 0, 0, 0, -1.295, 0, 0]\n",
               "config.toml: task.x0[7]: the start tube E(x0, tube.eps I) leaves the bounder's "
               "domain: |x0[7]| + sqrt(tube.eps) must be <= 1.3 (got 1.295 + 0.01)");
  EXPECT_ERROR("[tube]\neps = 4\n", "config.toml: tube.eps: the start tube E(x0, tube.eps I)");
  EXPECT_ERROR("[task]\nx0 = [-1e300, 2, 0, 0, 0, 0, 0, 0, 0, 0]\n",
               "config.toml: task.x0[0]: must be in [-1e6, 1e6] (got -1e+300)");
  EXPECT_ERROR("[task]\nxref = [3, 3, 1e7, 0, 0, 0, 0, 0, 0, 0]\n", "config.toml: task.xref[2]:");
  EXPECT_ERROR("[model]\nwall = 1e300\n", "config.toml: model.wall: must be in [-1e6, 1e6]");
  EXPECT_EQ(errorOf("[task]\nx0 = [0, 2, 0, 0, 0, 0, 0, -1.295, 0, 0]\n[tube]\nenabled = false\n"),
            "");
}

// The memory estimate: refused above the limit with the key that drives it, before anything
// is allocated.
TEST(MemoryEstimate, RefusesRunsThatWouldNotFitAndNamesTheKey) {
  // A million runs fit: each is folded into the campaign's digest when it ends.
  EXPECT_EQ(errorOf("[sim]\nruns = 1000000\n"), "");
  EXPECT_ERROR("[tube]\ncertify_step = 2e-7\n", "GB of memory (limit 4 GB)");
  EXPECT_ERROR("[tube]\ncertify_step = 2e-7\n",
               "config.toml: tube.certify_step: the run would need about");
  EXPECT_ERROR("[ce]\nN = 150\n[tube]\nN = 150\n", "config.toml: tube.N: the run would need");
  EXPECT_EQ(errorOf("[ce]\nN = 100\n[tube]\nN = 100\n"), "");  // 3.3 GB: slow, but it fits
  EXPECT_ERROR("[sim]\nduration = 2000\nfine_period = 2e-4\n",
               "config.toml: sim.duration: the run would need");
}

TEST(MemoryEstimate, ScalesWithItsKeysAndMatchesTheRunOptions) {
  const ScenarioRunOptions run;
  const MemoryShape shape;
  EXPECT_EQ(shape.recordRuns, run.recordRuns);
  EXPECT_EQ(shape.recordEvery, run.recordEvery);
  auto total = [](const ScenarioConfig& c, const MemoryShape& s) {
    double b = 0;
    for (const MemoryPart& p : estimateMemory(c, s)) b += p.bytes;
    return b;
  };
  auto part = [](const ScenarioConfig& c, const MemoryShape& s, const std::string& what) {
    for (const MemoryPart& p : estimateMemory(c, s))
      if (p.what.find(what) != std::string::npos) return p.bytes;
    return -1.0;
  };
  ScenarioConfig c = defaults();
  const double base = total(c, shape);
  EXPECT_GT(base, 1e6);  // the default: some MB
  EXPECT_LT(base, 1e9);
  // The results do not grow with the runs (they are folded into a digest as they finish),
  // only with the recorded ones and the workers.
  const double r1 = part(c, shape, "tube MPC samples");
  c.sim.runs = 1000000;
  EXPECT_EQ(part(c, shape, "tube MPC samples"), r1);
  MemoryShape moreRecorded = shape;
  moreRecorded.recordRuns = 2 * shape.recordRuns;
  EXPECT_GT(part(c, moreRecorded, "tube MPC samples"), 1.5 * r1);
  // Each worker thread has its own publication buffers and solvers.
  c = defaults();
  MemoryShape four = shape;
  four.jobs = 4;
  EXPECT_GT(part(c, four, "publication buffers"), 1.5 * part(c, shape, "publication buffers"));
  EXPECT_GT(part(c, four, "tube OCP solvers"), 1.5 * part(c, shape, "tube OCP solvers"));
  // Without the tube controller only the certainty-equivalent parts remain.
  MemoryShape ceOnly = shape;
  ceOnly.tube = false;
  EXPECT_EQ(part(c, ceOnly, "publication buffers"), -1.0);
  EXPECT_LT(total(c, ceOnly), base);
  // The run command checks again with its worker count.
  EXPECT_NO_THROW(checkMemory(c, shape, "x"));
  MemoryShape many = shape;
  many.jobs = limits::kMaxJobs;
  c.tube.certifyStep = 1e-5;
  EXPECT_NO_THROW(checkMemory(c, shape, "x"));
  EXPECT_THROW(checkMemory(c, many, "x"), InvalidInput);
}

}  // namespace
}  // namespace tubempc
