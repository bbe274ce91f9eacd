// The stored invariant set (docs/invariant.md, "The stored set"): the quadrotor's shipped set
// verifies for its default scenario and is what its controller uses, the command's JSON
// round-trips bit for bit, and every check that guards the cache is shown able to fail.
#include "tubempc/scenario/stored_invariant_set.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_config.hpp"
#include "test_util.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"

namespace tubempc {
namespace {

const std::string kSource = "models/quadrotor/invariant_set.json";

struct QuadrotorCase {
  ScenarioConfig c = defaultScenario();
  Quadrotor m{quadrotorParams(c.model)};
  QuadrotorBounder b{m, QuadrotorBounder::parseForm(c.tube.bounder)};
};

TEST(StoredInvariantSet, TheQuadrotorsShippedSetVerifiesAndIsTheControllersSet) {
  const QuadrotorCase q;
  ASSERT_FALSE(shippedInvariantSet("quadrotor").empty());
  std::string why = "unset";
  const InvariantSet<10, 3> set = shippedSetFor(q.c, q.m, q.b, why);
  ASSERT_EQ(set.status, InvariantStatus::Ok) << why;
  EXPECT_TRUE(why.empty());
  EXPECT_TRUE(set.stored);
  EXPECT_LE(set.check.maxEigPhi, 0);
  EXPECT_GE(set.check.inputMarginMin, 0);
  EXPECT_GE(set.check.stateMarginMin, 0);
  EXPECT_GT(set.scale, 1);  // the largest set, not the smallest
  // The controller's settings take it (the search would not set `stored`, and takes seconds).
  ASSERT_EQ(q.c.tube.terminalSet, TerminalSetUse::Backup);
  const InvariantSet<10, 3> used = terminalInvariantSet(q.c, q.m, q.b);
  EXPECT_TRUE(used.stored);
  const TubeOcpSettings s = tubeSettings(q.c, q.m);
  EXPECT_EQ(s.terminalSet.shape, set.Q);
  EXPECT_EQ(s.terminalSet.gain, set.K);
}

TEST(StoredInvariantSet, ASetTheCheckRejectsIsNotUsed) {
  const QuadrotorCase q;
  const StoredInvariantSet good =
      parseStoredInvariantSet(shippedInvariantSet("quadrotor"), kSource);
  const Vec<10> xref = q.c.task.xref;
  std::string why;
  ASSERT_EQ(verifyStoredSet(good, q.m, q.b, xref, why).status, InvariantStatus::Ok) << why;

  StoredInvariantSet s = good;
  s.K *= 100;  // gains that leave the input box from the set's boundary
  EXPECT_EQ(verifyStoredSet(s, q.m, q.b, xref, why).status, InvariantStatus::NotFound);
  EXPECT_NE(why.find("checkInvariantSet rejects it"), std::string::npos) << why;

  s = good;
  s.K.setZero();  // no feedback: the tube ODE grows the set (Phi > 0)
  const InvariantSet<10, 3> open = verifyStoredSet(s, q.m, q.b, xref, why);
  EXPECT_EQ(open.status, InvariantStatus::NotFound);
  EXPECT_GT(open.check.maxEigPhi, 0);

  s = good;
  s.Q *= 1e4;  // reaches past the wall and out of the bounder's domain
  EXPECT_EQ(verifyStoredSet(s, q.m, q.b, xref, why).status, InvariantStatus::NotFound);

  s = good;
  s.xref(0) += 0.1;
  EXPECT_EQ(verifyStoredSet(s, q.m, q.b, xref, why).status, InvariantStatus::NotFound);
  EXPECT_EQ(why, "its centre is not task.xref");

  s = good;
  s.K = MatXX::Zero(2, 10);
  EXPECT_EQ(verifyStoredSet(s, q.m, q.b, xref, why).status, InvariantStatus::NotFound);
  EXPECT_EQ(why, "its sizes are not the model's");

  s = good;
  s.uref(0) += 0.01;
  EXPECT_EQ(verifyStoredSet(s, q.m, q.b, xref, why).status, InvariantStatus::NotFound);
  EXPECT_EQ(why, "u_ref does not hold x_ref at rest (f(x_ref, q_w) + G u_ref != 0)");

  // Other parameters: stronger gravity needs more thrust, stronger wind another Phi; the same
  // numbers are no longer this model's set.
  QuadrotorParams heavy = quadrotorParams(q.c.model), windy = heavy;
  heavy.g *= 1.5;
  windy.Qw *= 100;
  for (const QuadrotorParams& p : {heavy, windy}) {
    const Quadrotor mp(p);
    const QuadrotorBounder bp(mp, QuadrotorBounder::parseForm(q.c.tube.bounder));
    EXPECT_EQ(verifyStoredSet(good, mp, bp, xref, why).status, InvariantStatus::NotFound);
  }

  // Another size of set is not taken either.
  ScenarioConfig smallest = q.c;
  smallest.tube.terminalSetSize = TerminalSetSize::Smallest;
  EXPECT_EQ(shippedSetFor(smallest, q.m, q.b, why).status, InvariantStatus::NotFound);
  EXPECT_EQ(why, "it is the largest set, not the smallest");
}

TEST(StoredInvariantSet, TextThatIsNotASetIsAClearError) {
  const nlohmann::json good = nlohmann::json::parse(shippedInvariantSet("quadrotor"));
  auto message = [](const std::string& text) -> std::string {
    try {
      parseStoredInvariantSet(text, "set.json");
    } catch (const InvalidInput& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_EQ(message("{"), "set.json: not a JSON object (the output of `tubempc invariant --json`)");
  EXPECT_EQ(message(R"({"error": "no set", "lmis": 3})"), "set.json: holds no set: \"no set\"");
  nlohmann::json j = good;
  j.erase("K_ref");
  EXPECT_EQ(message(j.dump()), "set.json: K_ref: missing");
  j = good;
  j["Q_ref"][2].erase(4);
  EXPECT_EQ(message(j.dump()), "set.json: Q_ref: rows of different lengths");
  j = good;
  j["u_ref"][1] = "x";
  EXPECT_EQ(message(j.dump()), "set.json: u_ref: entry 2 is not a finite number");
  j = good;
  j["kappa"] = -1.0;
  EXPECT_EQ(message(j.dump()), "set.json: lambda and kappa must be positive");
}

// The command's JSON is the stored format: what it prints parses back to the very numbers it
// found (shortest round-trip printing), and the parsed set verifies (the pendulum, seconds).
TEST(StoredInvariantSet, TheCommandsJsonRoundTripsBitForBit) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  const std::string cfg = std::string(TUBEMPC_SOURCE_DIR) + "/models/pendulum/scenario.toml";
  const auto run = testing::runApp("invariant " + cfg + " --json");
  ASSERT_EQ(run.status, 0) << run.out;
  const StoredInvariantSet s = parseStoredInvariantSet(run.out, "stdout");
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(s.model, "pendulum");
  EXPECT_EQ(s.Q(1, 1), j["Q_ref"][1][1].get<double>());
  EXPECT_EQ(j["stored_set"], "the model ships none");
  EXPECT_EQ(j["bounder"], "auto");
  // The trace the search printed is the parsed Q's, to the last bit.
  const ScenarioConfig c = loadScenario(cfg);
  EXPECT_EQ(s.Q.trace(), j["trace"].get<double>());
  EXPECT_EQ(s.scale, j["scale"].get<double>());
  EXPECT_EQ(s.xref, c.task.xref);
}

}  // namespace
}  // namespace tubempc
