#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "quadrotor/bounder.hpp"
#include "quadrotor/instances.hpp"  // the shared instances
#include "quadrotor/settings.hpp"
#include "quadrotor/task.hpp"
#include "tubempc/control/tube_init.hpp"

using namespace tubempc;
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

namespace {
struct TubeFixture {
  Quadrotor m;
  QuadrotorTask task;
  QuadrotorBounder b{m};
  TubeOcp<Dyn> ocp{Dyn(m, b), quadrotorTubeSettings(m)};
  RtiOptions opt;
  std::vector<VecX> ceU;

  TubeFixture() {
    opt.rolloutNodes = true;
    opt.meritLineSearch = true;
    opt.hessian = HessianKind::Bfgs;
    opt.trustRadius = 0.3;
    ceU = ceCentreInputs(CeOcp<Quadrotor>(m, quadrotorCeSettings(m)), task.x0, 3);
    EXPECT_EQ(ceU.size(), 3u);
  }
};
}  // namespace

namespace {
// (7) and (10) at every RK4 node of the solver's last preparation.
double worstNodeViolation(const TubeFixture& fx, const RtiSolver<TubeOcp<Dyn>>& rti) {
  const auto& sys = fx.m.system();
  double worst = -INFINITY;
  for (int k = 0; k < 3; ++k)
    for (int s = 0; s <= 3; ++s) {
      const VecX& z = rti.nodeState(k, s);
      EXPECT_TRUE(fx.ocp.stateValid(z)) << k << " " << s;
      const Mat<10, 10> Q = TubeOcp<Dyn>::shape(z);
      const Vec<35> v = rti.controls()[k];
      Mat<3, 10> K;
      Dyn::Layout::unpackK(v, K);
      const Vec<3> ux = v.segment<3>(Dyn::Layout::kUx);
      worst = std::max(worst, tightenedBoundViolation<10, 3>(sys.U, ux, K, Q));
      worst = std::max(worst, z(0) + std::sqrt(Q(0, 0)) - 4.0);
    }
  return worst;
}
}  // namespace

TEST(TubeRti, ReducedProblemOverTheCentreInputsGivesAValidTube) {
  TubeFixture fx;
  const auto init = initialiseTube(fx.ocp, fx.task.x0, fx.ceU, fx.opt, 30);
  ASSERT_EQ(init.status, TubeInitStatus::Ok) << init.detail;
  EXPECT_LT(init.reducedIterations, 30);  // converged
  RtiSolver<TubeOcp<Dyn>> rti(fx.ocp, fx.opt);
  ASSERT_TRUE(rti.setControls(fx.task.x0, init.reduced));
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_LE(worstNodeViolation(fx, rti), 1e-7);
  // The reduced problem only moved u_x: lambda, kappa, K are the heuristic ones.
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(init.reduced[k](0), init.heuristic[k](0), 1e-12);
    EXPECT_LT((init.reduced[k].tail(30) - init.heuristic[k].tail(30)).norm(), 1e-12);
  }
}

TEST(TubeRti, FullProblemIterationsDescendAndKeepTheTubeValid) {
  // SQP on the full problem (damped BFGS, adaptive trust region, l1-merit line search):
  // every iteration succeeds, the cost falls well below the reduced problem's, every node Q
  // stays positive definite (rollout + step halving), and the iterate stays nearly feasible.
  // (Convergence to high accuracy is slow on this flat problem: see docs/solver.md.)
  TubeFixture fx;
  const auto init = initialiseTube(fx.ocp, fx.task.x0, fx.ceU, fx.opt, 30);
  ASSERT_EQ(init.status, TubeInitStatus::Ok) << init.detail;
  RtiSolver<TubeOcp<Dyn>> rti(fx.ocp, fx.opt);
  ASSERT_TRUE(rti.setControls(fx.task.x0, init.reduced));
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  const double cost0 = rti.info().cost;
  for (int it = 0; it < 20; ++it) {
    ASSERT_EQ(rti.prepare(), RtiStatus::Ok) << "iteration " << it;
    const std::vector<VecX> before = rti.controls();
    const RtiStatus st = rti.feedback(fx.task.x0);
    ASSERT_TRUE(st == RtiStatus::Ok || st == RtiStatus::StepRejected) << to_string(st);
    if (st == RtiStatus::StepRejected) {  // the previous controls are kept
      for (int k = 0; k < 3; ++k) EXPECT_EQ((rti.controls()[k] - before[k]).norm(), 0.0);
    }
  }
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_LT(rti.info().cost, cost0 - 0.1);
  EXPECT_LE(worstNodeViolation(fx, rti), 1e-2);
  EXPECT_LE(rti.info().violation, 1e-2);
}

TEST(TubeRti, PrepareAndFeedbackAllocateNothing) {
  TubeFixture fx;
  const auto init = initialiseTube(fx.ocp, fx.task.x0, fx.ceU, fx.opt, 30);
  ASSERT_EQ(init.status, TubeInitStatus::Ok) << init.detail;
  RtiSolver<TubeOcp<Dyn>> rti(fx.ocp, fx.opt);
  ASSERT_TRUE(rti.setControls(fx.task.x0, init.reduced));
  VecX x = fx.task.x0;
  tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 3; ++i) {
    rti.prepare();
    rti.feedback(x);
    rti.shift();
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
}
