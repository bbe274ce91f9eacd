// The zero-order tube mode (docs/method.md section 10): its centre problem's back-offs are the
// Q terms of the full tube OCP at the same tube, its closed loop on the default scenario keeps
// the wall and its tubes under the computation delay and adversarial disturbances, its update
// allocates nothing, and certification still rejects what the back-offs let through.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "quadrotor_loop.hpp"
#include "test_util.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/scenario/model_registry.hpp"

using namespace tubempc;
using World = tubempc::testing::QuadrotorLoop;
using Dyn = World::Dyn;
using Layout = Dyn::Layout;
using Tube = World::Tube;

namespace {

constexpr int nx = Dyn::nx, nu = Dyn::nu, nv = Dyn::nv;

// The default scenario in the zero-order mode.
ScenarioConfig zeroOrderScenario() {
  ScenarioConfig c = defaultScenario();
  c.tube.mode = TubeMode::ZeroOrder;
  return c;
}

class ZeroOrder : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { w_ = std::make_unique<World>(zeroOrderScenario()); }
  static void TearDownTestSuite() { w_.reset(); }
  static const World& w() { return *w_; }

 private:
  inline static std::unique_ptr<World> w_;
};

}  // namespace

TEST_F(ZeroOrder, BackoffsAreTheFullOcpsQTermsAtTheSameTube) {
  // At any tube (q, Q) and controls (lambda, kappa, u_x, K), each constraint's margin in the
  // centre problem (bound minus value) equals the full tube OCP's, row by row.
  const TubeOcp<Dyn>& full = w().ocp;
  ZeroOrderOcp<Dyn> zo(full);
  const OcpDims& d = full.dims();
  const OcpDims& dz = zo.dims();
  ASSERT_EQ(dz.nx, nx);
  ASSERT_EQ(dz.nu, nu);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> un(-0.3, 0.3);
  const int nodes = d.N * d.steps + 1;
  std::vector<Mat<nx, nx>> Q(nodes);
  for (auto& Qn : Q) Qn = tubempc::testing::randomSpd<nx>(rng, 1e-4, 4e-3);
  std::vector<Mat<nu, nx>> K(d.N);
  std::vector<Vec<nv>> v(d.N);
  for (int k = 0; k < d.N; ++k) {
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nx; ++j) K[k](i, j) = un(rng);
    v[k] = Layout::packControls(1.0, 2.0, Vec<nu>(w().ocp.settings().uref), K[k]);
  }
  ASSERT_TRUE(zo.setBackoffs(Q, K));
  const Vec<nx> q = w().cfg.task.x0 + 0.1 * Vec<nx>::Ones();
  NodeEval ef(d.nx, d.nu, d.nr, d.nh), ez(dz.nx, dz.nu, dz.nr, dz.nh);
  const auto& sys = w().m.system();
  for (int k = 0; k < d.N; ++k) {
    const VecX vk = v[k];
    const VecX ux = vk.segment(Layout::kUx, nu);
    Vec<nu> worst7 = Vec<nu>::Constant(-INFINITY);  // the full OCP's tightest (7) margin
    for (int s = 0; s <= d.steps; ++s) {
      const VecX z = Layout::packState(q, Q[k * d.steps + s]);
      ASSERT_TRUE(full.node(k, s, z, vk, ef, false));
      ASSERT_TRUE(zo.node(k, s, VecX(q), ux, ez, false));
      // (10) (and any domain rows) follow the 2 nu rows of (7) in the full OCP.
      for (int r = 0; r < dz.nh; ++r) {
        const int fr = 2 * nu + r;
        EXPECT_NEAR(ez.hhi(r) - ez.h(r), ef.hhi(fr) - ef.h(fr), 1e-9) << k << "," << s << "," << r;
      }
      for (int i = 0; i < nu; ++i) worst7(i) = std::max(worst7(i), ef.h(2 * i) - ef.hhi(2 * i));
    }
    // (7): u_x at its tightened bound in the centre problem is where the full OCP's worst node
    // of the interval is active.
    for (int i = 0; i < nu; ++i)
      EXPECT_NEAR(ux(i) - zo.uhi(k)(i), worst7(i), 1e-9) << "interval " << k << " input " << i;
    EXPECT_TRUE((zo.ulo(k).array() >= sys.U.lo.array()).all());
  }
  // The terminal tail rows: the same margins at Q(T).
  const OcpDims& dt = d;
  NodeEval tf(dt.nx, dt.nu, std::max(dt.nrT, 1), std::max(dt.nhT, 1)),
      tz(dz.nx, dz.nu, std::max(dz.nrT, 1), std::max(dz.nhT, 1));
  ASSERT_GT(dz.nhT, 0) << "the default scenario has braking-tail rows";
  ASSERT_TRUE(full.terminal(Layout::packState(q, Q.back()), tf, false));
  ASSERT_TRUE(zo.terminal(VecX(q), tz, false));
  for (int r = 0; r < dz.nhT; ++r) EXPECT_NEAR(tz.hhi(r) - tz.h(r), tf.hhi(r) - tf.h(r), 1e-9);
}

TEST_F(ZeroOrder, ABackoffWiderThanTheInputRangeClosesTheBox) {
  ZeroOrderOcp<Dyn> zo(w().ocp);
  const OcpDims& d = zo.dims();
  std::vector<Mat<nx, nx>> Q(d.N * d.steps + 1, 1e4 * Mat<nx, nx>::Identity());
  std::vector<Mat<nu, nx>> K(d.N, Mat<nu, nx>::Ones());
  ASSERT_TRUE(zo.setBackoffs(Q, K));
  for (int k = 0; k < d.N; ++k) EXPECT_EQ(zo.ulo(k), zo.uhi(k));
  Q[1](0, 0) = NAN;
  EXPECT_FALSE(zo.setBackoffs(Q, K));
}

TEST_F(ZeroOrder, ClosedLoopWithDelayKeepsTheWallAndItsTubes) {
  ASSERT_GT(w().cfg.tube.loop.delay, 0.0);
  for (SimDisturbance dist :
       {SimDisturbance::None, SimDisturbance::Uniform, SimDisturbance::Adversarial})
    for (std::uint64_t seed : {1, 2}) {
      const RunResult r = w().run(w().options(dist, seed));
      const std::string what = std::string(choiceName(dist)) + " seed " + std::to_string(seed);
      EXPECT_EQ(r.tubeExits, 0) << what << ": max ratio " << r.maxTubeRatio;
      EXPECT_FALSE(r.violated()) << what << ": max excess " << r.maxExcess;
      EXPECT_EQ(r.inputViolations, 0) << what;
      EXPECT_EQ(r.handoverRejects + r.handoverFailures, 0) << what;
      EXPECT_EQ(r.expiredSteps, 0) << what;
      EXPECT_LE(r.fallbacks, r.samples / 10) << what;  // nearly every sample publishes
      EXPECT_LT(r.finalError, 0.3) << what;            // and the plant gets to hover
      for (const RtiInfo& i : r.rti) EXPECT_EQ(i.status, RtiStatus::Ok) << what;
    }
}

TEST_F(ZeroOrder, UpdateAllocatesNothing) {
  TubeController<Dyn> c(w().ocp, tubeRtiOptions(), w().topt);
  c.start(w().st);
  Tube active = w().initial, back = c.makeBuffer();
  const VecX x0 = w().cfg.task.x0;
  ASSERT_EQ(c.update(0.0, x0, {0.05, &active}, back), TubeUpdate::Published);  // warm-up
  std::swap(active, back);
  const VecX x1 = active.sample(1, 0).q;
  TubeUpdate up;
  {
    tubempc::testing::AllocationScope scope;
    up = c.update(0.2, x1, {0.05, &active}, back);
    EXPECT_EQ(scope.heapCalls(), 0u);
  }
  EXPECT_EQ(up, TubeUpdate::Published) << to_string(c.certification().status);
  EXPECT_EQ(c.iterationsDone(), w().topt.iterations);
}

TEST_F(ZeroOrder, CertificationRejectsWhatTheBackoffsLetThrough) {
  // 0.1 mm from the wall the tube's start E(x, eps I) (half-width 1 cm) already crosses it:
  // the centre problem's tightened (10) is infeasible, its relaxed QP still returns a step,
  // and certification must refuse the tube.
  TubeController<Dyn> c(w().ocp, tubeRtiOptions(), w().topt);
  c.start(w().st);
  VecX x = w().cfg.task.x0;
  x(0) = modelParams<QuadrotorParams>(w().cfg.model).wall - 1e-4;
  Tube out = c.makeBuffer();
  const TubeUpdate up = c.update(0.0, x, out);
  EXPECT_NE(up, TubeUpdate::Published);
  EXPECT_EQ(c.certification().status, CertifyStatus::StateConstraint)
      << to_string(c.certification().status);
  EXPECT_GT(c.certification().worstState, 0.0);
}

TEST_F(ZeroOrder, RefusesATerminalSetInTheOcp) {
  ScenarioConfig cfg = zeroOrderScenario();
  cfg.tube.terminalSet = TerminalSetUse::Hard;
  try {
    validateScenario(cfg, "test");
    FAIL() << "a hard terminal set with the zero-order mode was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("tube.mode"), std::string::npos) << e.what();
  }
  TubeOcpSettings s = w().ocp.settings();
  s.terminalSet.mode = TubeOcpSettings::TerminalSet::Mode::Soft;
  const TubeOcp<Dyn> soft(Dyn(w().m, w().b), s);
  EXPECT_THROW(TubeController<Dyn>(soft, tubeRtiOptions(), w().topt), InvalidInput);
}
