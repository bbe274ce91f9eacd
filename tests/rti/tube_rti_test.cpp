#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "alloc_counter.hpp"
#include "quadrotor/bounder.hpp"
#include "quadrotor/settings.hpp"
#include "quadrotor/task.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "test_util.hpp"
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

namespace {
// Every entry of a and b the same, bit for bit (the sign of a zero too).
bool sameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}
void expectSameEval(const NodeEval& a, const NodeEval& b, bool derivatives) {
  EXPECT_TRUE(sameBits(a.r, b.r));
  EXPECT_EQ(a.c, b.c);
  EXPECT_TRUE(sameBits(a.h, b.h));
  EXPECT_TRUE(sameBits(a.hlo, b.hlo));
  EXPECT_TRUE(sameBits(a.hhi, b.hhi));
  if (!derivatives) return;
  EXPECT_TRUE(sameBits(a.Jr, b.Jr));
  EXPECT_TRUE(sameBits(a.g, b.g));
  EXPECT_TRUE(sameBits(a.Jh, b.Jh));
}
}  // namespace

// node() and terminal() write their derivatives' fixed zero pattern once per NodeEval and then
// only the structural entries, and skip the derivatives where they are not needed: a reused
// NodeEval holds, after every call, what a fresh one gets, bit for bit.
TEST(TubeRti, ReusedNodeEvalsHoldWhatFreshOnesGet) {
  TubeFixture fx;
  const OcpDims& d = fx.ocp.dims();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  NodeEval node(d.nx, d.nu, d.nr, d.nh), term(d.nx, d.nu, d.nrT, d.nhT);
  for (int trial = 0; trial < 8; ++trial) {
    Vec<10> q = fx.task.x0;
    for (int i = 0; i < 10; ++i) q(i) += 0.3 * u(rng);
    const Mat<10, 10> Q = tubempc::testing::randomSpd<10>(rng, 1e-5, 1e-2);
    Mat<3, 10> K;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 10; ++j) K(i, j) = u(rng);
    const VecX z = Dyn::Layout::packState(q, Q);
    const VecX v = Dyn::Layout::packControls(
        1.0 + 0.5 * u(rng), 2.0 + u(rng),
        Vec<3>(fx.m.system().U.lo + 0.5 * (fx.m.system().U.hi - fx.m.system().U.lo)), K);
    for (const bool derivatives : {trial % 3 != 1, true}) {
      SCOPED_TRACE("trial " + std::to_string(trial) + (derivatives ? "" : ", values only"));
      NodeEval fresh(d.nx, d.nu, d.nr, d.nh), freshT(d.nx, d.nu, d.nrT, d.nhT);
      ASSERT_TRUE(fx.ocp.node(0, 1, z, v, fresh, true));
      ASSERT_TRUE(fx.ocp.node(0, 1, z, v, node, derivatives));
      expectSameEval(node, fresh, derivatives);
      ASSERT_TRUE(fx.ocp.terminal(z, freshT, true));
      ASSERT_TRUE(fx.ocp.terminal(z, term, derivatives));
      expectSameEval(term, freshT, derivatives);
    }
  }
}
