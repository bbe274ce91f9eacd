// The tube controller in closed loop where computing takes time (docs/handover.md): with the
// default scenario's hand-over delay every tube holds the state at hand-over, nothing exits
// its tube and the wall holds; a frozen high level leaves the plant on the backup tail,
// safe until the tail ends, after which expired_steps reports what follows; and the checks
// can fail: a disturbance far outside W breaks the tube and is counted.
#include "tubempc/sim/closed_loop.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <string_view>

#include "quadrotor_loop.hpp"

using namespace tubempc;
using World = tubempc::testing::QuadrotorLoop;  // the default scenario, computed once
using Dyn = World::Dyn;
using Tube = World::Tube;

namespace {

class ClosedLoop : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { w_ = std::make_unique<World>(); }
  static void TearDownTestSuite() { w_.reset(); }
  static const World& w() { return *w_; }
  static ClosedLoopOptions options(SimDisturbance disturbance, std::uint64_t seed = 1) {
    return w().options(disturbance, seed);
  }

 private:
  inline static std::unique_ptr<World> w_;
};

void expectSafe(const RunResult& r, std::string_view what) {
  EXPECT_EQ(r.tubeExits, 0) << what << ": max ratio " << r.maxTubeRatio;
  EXPECT_LE(r.maxTubeRatio, 1.0 + 1e-3) << what;
  EXPECT_FALSE(r.violated()) << what << ": max excess " << r.maxExcess;
  EXPECT_EQ(r.inputViolations, 0) << what;
  EXPECT_EQ(r.handoverRejects, 0) << what;
  EXPECT_EQ(r.handoverFailures, 0) << what;
}

}  // namespace

TEST_F(ClosedLoop, DefaultScenarioHasADelayAndEveryTubeHoldsTheStateAtHandover) {
  ASSERT_GT(w().cfg.tube.loop.delay, 0.0);  // the shipped default is not zero-delay
  for (SimDisturbance d :
       {SimDisturbance::None, SimDisturbance::Uniform, SimDisturbance::Adversarial}) {
    const std::string name(choiceName(d));
    const RunResult r = w().run(options(d));
    expectSafe(r, name);
    EXPECT_EQ(r.expiredSteps, 0) << name;
    // Nearly every sample publishes (docs/run.md: fallbacks), and the plant gets to hover.
    EXPECT_LE(r.fallbacks, 2) << name;
    EXPECT_LT(r.finalError, 0.3) << name;
    RecordProperty(name + "_max_ratio", std::to_string(r.maxTubeRatio));
  }
}

TEST_F(ClosedLoop, FrozenHighLevelRunsOnTheBackupTailUntilItEnds) {
  const double tail = w().topt.tail.intervals * w().cfg.tube.loop.dt;
  const double horizon = w().cfg.tube.loop.N * w().cfg.tube.loop.dt;
  ASSERT_GE(tail, 3.0);
  for (double from : {1.0, 2.0, 3.0}) {
    // 0.5 s: the horizon and the start of the tail carry the plant, then MPC resumes.
    ClosedLoopOptions o = options(SimDisturbance::Uniform, 7);
    o.freezeFrom = from;
    o.freezeFor = 0.5;
    const RunResult shortFreeze = w().run(o);
    expectSafe(shortFreeze, "0.5 s freeze");
    EXPECT_EQ(shortFreeze.expiredSteps, 0);
    EXPECT_EQ(shortFreeze.frozenSamples, 3);
    // The whole tail: the last tube published before the freeze runs out; until then the
    // plant stays in it and behind the wall, after it expired_steps counts the rest.
    o.freezeFor = 100.0;
    o.duration = from + w().cfg.tube.loop.delay + horizon + tail + 0.2;
    const RunResult longFreeze = w().run(o);
    expectSafe(longFreeze, "tail freeze");
    EXPECT_GT(longFreeze.tailSteps, 0.9 * tail / o.finePeriod);
    EXPECT_GT(longFreeze.expiredSteps, 0);
    EXPECT_LE(longFreeze.expiredSteps, 0.45 / o.finePeriod);
  }
}

TEST_F(ClosedLoop, DisturbancesFarOutsideWAreCaughtByTheChecks) {
  // Nothing is promised outside W: the exit count and the guard must see it.
  ClosedLoopOptions o = options(SimDisturbance::Adversarial, 3);
  o.scale = 4.0;
  o.duration = 3.0;
  const RunResult r = w().run(o);
  EXPECT_GT(r.tubeExits + r.handoverRejects, 0);
  EXPECT_GT(r.maxTubeRatio, 1.0);
}

TEST_F(ClosedLoop, LongRunsStayCertifiedAtHover) {
  // 20 s, far past the 6 s of the experiment: at hover the controller keeps publishing, so the
  // plant never runs past its tubes. With the regularisation anchored to the last solution
  // (a proximal term) the gains drifted and from t = 16 s on the backup tail failed (7) in
  // 16 of 20 samples; the tail then ran out and the braking input flew the quadrotor 78 m
  // from the target (control/tube_controller.hpp).
  for (SimDisturbance d : {SimDisturbance::None, SimDisturbance::Uniform}) {
    ClosedLoopOptions o = options(d, 5);
    o.duration = 20.0;
    const RunResult r = w().run(o);
    expectSafe(r, choiceName(d));
    EXPECT_LE(r.fallbacks, r.samples / 50) << choiceName(d);  // at most 2 %
    EXPECT_EQ(r.expiredSteps, 0) << choiceName(d);
    EXPECT_LT(r.finalError, 0.1) << choiceName(d);
  }
}
