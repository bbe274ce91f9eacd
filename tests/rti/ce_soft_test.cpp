// The certainty-equivalent OCP with soft state constraints (exact L1 slacks, ce_ocp.hpp), on
// the tests' cart at a wall (tests/cart_model.hpp): its derivatives are exact, the penalty is
// exact (the hard solution wherever that exists and the weight exceeds the multipliers; a
// smaller weight buys excess), and past the wall the QP stays feasible without relaxation.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "cart_model.hpp"
#include "test_util.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"

using namespace tubempc;
using tubempc::testing::Cart;

namespace {
using Ocp = CeOcp<Cart>;
constexpr int nx = 2, nu = 1;

CeOcpSettings softSettings(double w) { return tubempc::testing::cartCeSettings(0.9, w); }

// [r; h; c] of node s of an interval as a function of z = (x, u).
Eigen::VectorXd nodeValues(const Ocp& p, int s, const Eigen::VectorXd& z) {
  const OcpDims& d = p.dims();
  NodeEval e(d.nx, d.nu, d.nr, d.nh);
  EXPECT_TRUE(p.node(0, s, z.head(d.nx), z.tail(d.nu), e, true));
  Eigen::VectorXd v(d.nr + d.nh + 1);
  v << e.r, e.h, e.c;
  return v;
}

// Hard SQP from x; returns its controls (nu entries each).
std::vector<VecX> solve(const Ocp& p, const VecX& x, RtiSolver<Ocp>& rti) {
  EXPECT_TRUE(rti.setControls(x, std::vector<VecX>(p.dims().N, p.startControl())));
  const RtiStatus st = rti.sqp(x, 100);
  EXPECT_EQ(st, RtiStatus::Ok) << to_string(st);
  return rti.controls();
}

// The largest sum over the nodes of one interval of the wall rows' multipliers, divided by dt:
// the weight above which the L1 penalty is exact (the slack's stationarity condition).
double exactWeight(const RtiSolver<Ocp>& rti, const OcpDims& d) {
  const VecX& y = rti.qpSolution().yConstr;
  const int perInterval = (d.steps + 1) * d.nh;
  double w = 0;
  for (int k = 0; k < d.N; ++k) w = std::max(w, y.segment(k * perInterval, perInterval).sum());
  return w / d.dt;
}
}  // namespace

TEST(CeSoft, SlackProblemDerivativesMatchFiniteDifferences) {
  const Cart m;
  CeOcpSettings s = softSettings(7.0);
  s.PT = MatXX::Identity(nx, nx) + 0.1 * MatXX::Ones(nx, nx);  // a full terminal weight too
  const Ocp p(m, s);
  const OcpDims& d = p.dims();
  ASSERT_EQ(p.slacks(), 1);
  ASSERT_EQ(d.nu, nu + 1);
  EXPECT_EQ(d.nhT, 0);  // the end node of the last interval carries the row instead
  Eigen::VectorXd z(nx + d.nu);
  z << 0.7, -0.6, 0.3, 0.35;
  for (int node : {0, 1, 2}) {
    NodeEval e(d.nx, d.nu, d.nr, d.nh);
    ASSERT_TRUE(p.node(0, node, z.head(nx), z.tail(d.nu), e, true));
    MatXX J(d.nr + d.nh + 1, nx + d.nu);
    J << e.Jr, e.Jh, e.g.transpose();
    const MatXX F = tubempc::testing::fdJacobian(
        [&](const Eigen::VectorXd& v) { return nodeValues(p, node, v); }, z);
    EXPECT_LT((F - J).cwiseAbs().maxCoeff(), 1e-7) << "node " << node;
    EXPECT_EQ(e.Jh(0, nx + nu), -1.0);  // C^T x - s <= c
  }
  // Control residual (input weight and the slacks' quadratic).
  auto ctrl = [&](const Eigen::VectorXd& u) {
    VecX r(d.nru);
    MatXX Ju(d.nru, d.nu);
    p.controlResidual(0, u, r, Ju);
    return Eigen::VectorXd(r);
  };
  VecX r(d.nru);
  MatXX Ju(d.nru, d.nu);
  ASSERT_TRUE(p.controlResidual(0, z.tail(d.nu), r, Ju));
  EXPECT_LT((tubempc::testing::fdJacobian(ctrl, z.tail(d.nu)) - Ju).cwiseAbs().maxCoeff(), 1e-8);
  // Dynamics: the slacks do not enter.
  auto flow = [&](const Eigen::VectorXd& v) {
    VecX xd(nx);
    p.dynamics(v.head(nx), v.tail(d.nu), xd, nullptr);
    return Eigen::VectorXd(xd);
  };
  VecX xd(nx);
  MatXX Jd = MatXX::Constant(nx, nx + d.nu, NAN);  // the problem must write every entry
  ASSERT_TRUE(p.dynamics(z.head(nx), z.tail(d.nu), xd, &Jd));
  EXPECT_LT((tubempc::testing::fdJacobian(flow, z) - Jd).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(Jd.col(nx + nu).norm(), 0.0);
  // Terminal residual with the full weight: 1/2 |r|^2 = (x - xref)^T PT (x - xref).
  NodeEval t(d.nx, d.nu, d.nrT, d.nhT);
  ASSERT_TRUE(p.terminal(z.head(nx), t, true));
  const VecX dx = z.head(nx) - s.xref;
  EXPECT_NEAR(0.5 * t.r.squaredNorm(), dx.dot(s.PT * dx), 1e-9 * dx.dot(s.PT * dx));
  auto term = [&](const Eigen::VectorXd& x) {
    NodeEval e(d.nx, d.nu, d.nrT, d.nhT);
    p.terminal(x, e, true);
    return Eigen::VectorXd(e.r);
  };
  EXPECT_LT(
      (tubempc::testing::fdJacobian(term, z.head(nx)) - t.Jr.leftCols(nx)).cwiseAbs().maxCoeff(),
      1e-7);
}

TEST(CeSoft, ZeroOrInfiniteWeightIsTheHardProblem) {
  const Cart m;
  for (double w : {0.0, double(INFINITY)}) {
    const Ocp p(m, softSettings(w));
    EXPECT_EQ(p.slacks(), 0);
    EXPECT_EQ(p.dims().nu, nu);
    EXPECT_EQ(p.dims().nhT, 1);
  }
  EXPECT_THROW(Ocp(m, softSettings(-1.0)), InvalidInput);
  EXPECT_THROW(Ocp(m, softSettings(NAN)), InvalidInput);
}

// A wall the target lies behind (x1 <= 0.6, target x1 = 0.9): the hard optimum presses on it
// with a positive multiplier. Above the exactness weight the soft optimum is the hard one;
// well below it the soft optimum buys excess to track.
TEST(CeSoft, PenaltyIsExactAboveTheMultipliersAndCutsInBelow) {
  const double wall = 0.6;
  const Cart m(wall);
  const VecX x = (VecX(nx) << 0.4, 0.0).finished();  // at rest 0.2 from the wall
  const Ocp hard(m, softSettings(0.0));
  RtiSolver<Ocp> rh(hard);
  const std::vector<VecX> uh = solve(hard, x, rh);
  ASSERT_EQ(rh.prepare(), RtiStatus::Ok);
  ASSERT_EQ(rh.feedback(x), RtiStatus::Ok);
  const double wStar = exactWeight(rh, hard.dims());
  ASSERT_GT(wStar, 0.1) << "the wall must be active in the hard optimum";
  RecordProperty("exactWeight", std::to_string(wStar));

  const Ocp soft(m, softSettings(2.0 * wStar));
  RtiSolver<Ocp> rs(soft);
  const std::vector<VecX> us = solve(soft, x, rs);
  for (int k = 0; k < hard.dims().N; ++k) {
    EXPECT_LT((us[k].head(nu) - uh[k]).cwiseAbs().maxCoeff(), 1e-6) << "interval " << k;
    EXPECT_LT(us[k](nu), 1e-8) << "interval " << k;
  }

  const Ocp cheap(m, softSettings(0.25 * wStar));
  RtiSolver<Ocp> rc(cheap);
  const std::vector<VecX> uc = solve(cheap, x, rc);
  double maxSlack = 0, maxX1 = -INFINITY;
  for (int k = 0; k < cheap.dims().N; ++k) maxSlack = std::max(maxSlack, uc[k](nu));
  ASSERT_EQ(rc.prepare(), RtiStatus::Ok);
  for (int k = 0; k < cheap.dims().N; ++k)
    for (int s = 0; s <= cheap.dims().steps; ++s) maxX1 = std::max(maxX1, rc.nodeState(k, s)(0));
  EXPECT_GT(maxSlack, 1e-3);
  EXPECT_GT(maxX1, wall + 1e-3);
}

// Past the wall the hard QP is infeasible (ce_rti_test); the soft one is solved as it is: no
// relaxation, the first slack covers the measurement's own excess, and it brakes. Allocation-
// free like the hard RTI.
TEST(CeSoft, QpPastTheWallIsFeasibleAndBrakes) {
  const Cart m;
  const Ocp p(m, softSettings(10.0));
  RtiSolver<Ocp> rti(p);  // relaxInfeasible off
  solve(p, VecX::Zero(nx), rti);
  const VecX past = (VecX(nx) << 1.2, 1.0).finished();  // 0.2 beyond the wall, driving on
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  ASSERT_EQ(rti.feedback(past), RtiStatus::Ok);
  EXPECT_FALSE(rti.info().relaxed);
  EXPECT_GE(rti.controls()[0](nu), 0.2 - 1e-9);
  EXPECT_LT(rti.controls()[0](0), 0.0);
  for (const VecX& u : rti.controls()) EXPECT_GE(u(nu), 0.0);
  tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 5; ++i) {
    rti.shift();
    rti.prepare();
    rti.feedback(past);
  }
  EXPECT_EQ(scope.allocations(), 0u);
}
