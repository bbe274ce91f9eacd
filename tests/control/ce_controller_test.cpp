// The certainty-equivalent controller of the default scenario (soft wall, ce.soft_weight): it
// crosses the wall undisturbed (its 1.2 s horizon cannot brake in time, method 8.5), counts the
// samples that cut into it, and returns to the target; with hard constraints it needs the
// relaxed QP instead and does not return. A NaN measurement is refused and the input kept.
#include "tubempc/control/ce_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "alloc_counter.hpp"
#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/closed_loop.hpp"

using namespace tubempc;

namespace {

// The nominal closed loop of the default scenario (1 ms plant steps: ~0.1 s of runtime).
RunResult nominalRun(const ScenarioConfig& cfg) {
  const Quadrotor m(quadrotorParams(cfg.model));
  const CeOcp<Quadrotor> ocp(m, ceControllerSettings(cfg, m));
  CeController<Quadrotor> c(ocp, ceRtiOptions(), cfg.ce.loop.iterations, cfg.ce.loop.shift);
  c.initialise(cfg.task.x0);
  ClosedLoopOptions o;
  o.disturbance = SimDisturbance::None;
  o.duration = cfg.sim.duration;
  o.finePeriod = 1e-3;
  o.errorWeight = cfg.task.Pdiag;  // the position error
  return runCeLoop(c, m, cfg.task.x0, cfg.task.xref, {cfg.ce.loop.period, cfg.ce.loop.delay}, o);
}

std::string num(double v) { return std::to_string(v); }

}  // namespace

TEST(CeController, SoftWallNominalRunCrossesCountsAndReturnsToTheTarget) {
  const ScenarioConfig cfg = defaultScenario();
  ASSERT_GT(cfg.ce.softWeight, 0.0);
  const RunResult r = nominalRun(cfg);
  EXPECT_TRUE(r.violated());        // the paper's Fig. 2 finding stays
  EXPECT_GT(r.softenedSamples, 0);  // ... and is counted, not reported "ok"
  EXPECT_LT(r.softenedSamples, r.samples);
  EXPECT_GT(r.maxSlack, 0.1);
  EXPECT_EQ(r.relaxedQps, 0);  // the soft QP is always feasible
  EXPECT_EQ(r.rtiFailures, 0);
  EXPECT_EQ(r.inputViolations, 0);
  EXPECT_LE(r.finalError, 0.2);
  RecordProperty("maxX1MinusWall", num(r.constraintMax.at(0)));
  RecordProperty("softenedSamples", r.softenedSamples);
  RecordProperty("finalError", num(r.finalError));
}

TEST(CeController, HardWallNeedsTheRelaxedQpAndDoesNotReturn) {
  ScenarioConfig cfg = defaultScenario();
  cfg.ce.softWeight = 0.0;  // hard constraints, relaxed when infeasible
  const RunResult r = nominalRun(cfg);
  EXPECT_TRUE(r.violated());
  EXPECT_GT(r.relaxedQps, 0);
  EXPECT_EQ(r.softenedSamples, 0);
  EXPECT_EQ(r.maxSlack, 0.0);
  EXPECT_GT(r.finalError, 1.0);  // it cannot brake in time for the wall (method 8.4)
  RecordProperty("finalError", num(r.finalError));
}

TEST(CeController, NonFiniteMeasurementIsRefusedAndTheInputKept) {
  const ScenarioConfig cfg = defaultScenario();
  const Quadrotor m(quadrotorParams(cfg.model));
  const CeOcp<Quadrotor> ocp(m, ceControllerSettings(cfg, m));
  CeController<Quadrotor> c(ocp, ceRtiOptions(), 1, true);
  c.initialise(cfg.task.x0);
  ASSERT_TRUE(c.update(cfg.task.x0));
  const VecX before = c.input();
  ASSERT_EQ(before.size(), 3);  // the slacks are stripped
  for (double bad : {double(NAN), double(INFINITY), -double(INFINITY)}) {
    VecX x = cfg.task.x0;
    x(4) = bad;
    const CeSample s = c.update(x);
    EXPECT_FALSE(s);
    EXPECT_EQ(s.status, RtiStatus::InvalidMeasurement);
    EXPECT_EQ(c.lastSample().status, RtiStatus::InvalidMeasurement);
    EXPECT_EQ(c.iterationsDone(), 0);
    EXPECT_EQ((c.input() - before).norm(), 0.0);
  }
  const CeSample ok = c.update(cfg.task.x0);
  EXPECT_TRUE(ok) << to_string(ok.status);
  EXPECT_TRUE(c.input().allFinite());
}

TEST(CeController, SoftUpdateAllocatesNothing) {
  const ScenarioConfig cfg = defaultScenario();
  const Quadrotor m(quadrotorParams(cfg.model));
  const CeOcp<Quadrotor> ocp(m, ceControllerSettings(cfg, m));
  ASSERT_GT(ocp.slacks(), 0);
  CeController<Quadrotor> c(ocp, ceRtiOptions(), 2, true);
  c.initialise(cfg.task.x0);
  VecX past = cfg.task.x0;
  past(0) = 4.3;  // past the wall: slacks active
  past(3) = 0.5;
  ASSERT_TRUE(c.update(past));  // warm-up
  VecX bad = past;
  bad(0) = NAN;
  tubempc::testing::AllocationScope scope;
  CeSample s;
  for (int i = 0; i < 3; ++i) s = c.update(past);
  c.update(bad);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(s.softened);
  EXPECT_GE(s.maxSlack, 0.3 - 1e-9);
  EXPECT_EQ(c.softenedSamples(), 4);
}
