// The RTI solver on a small problem of the tests' own: certainty-equivalent MPC of a cart
// pushed to 0.1 short of a wall (tests/cart_model.hpp). The SQP converges inside the
// constraints, the real-time phases allocate nothing, a bad measurement or an infeasible QP
// keeps the previous solution, and the relaxed QP steers back from beyond the wall. The
// paper's quadrotor is the point of tube_rti_test.cpp.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "cart_model.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"

using namespace tubempc;
using tubempc::testing::Cart;

namespace {

// From rest at the origin, the start controls hold the cart where it will be.
class CeRti : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(rti.setControls(x0, std::vector<VecX>(p.dims().N, VecX(p.startControl()))));
  }
  Cart m;
  VecX x0 = VecX::Zero(2);
  CeOcp<Cart> p{m, tubempc::testing::cartCeSettings()};
  RtiSolver<CeOcp<Cart>> rti{p};
};
}  // namespace

TEST_F(CeRti, SqpConvergesAndKeepsTheWallAtEveryNode) {
  const RtiStatus st = rti.sqp(x0, 50);
  ASSERT_EQ(st, RtiStatus::Ok) << to_string(st);
  EXPECT_LT(rti.iterations(), 50);
  EXPECT_LT(rti.info().stepNorm, 1e-9);
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  const int N = p.dims().N, steps = p.dims().steps;
  for (int k = 0; k < N; ++k) {
    for (int s = 0; s <= steps; ++s) EXPECT_LE(rti.nodeState(k, s)(0), Cart::kWall + 1e-7);
    EXPECT_LE(rti.controls()[k](0), 1.0 + 1e-9);
    EXPECT_GE(rti.controls()[k](0), -1.0 - 1e-9);
  }
  // It pushes toward the reference (x1: 0 -> 0.9), and the plan gets most of the way.
  EXPECT_GT(rti.controls()[0](0), 0.0);
  EXPECT_GT(rti.nodeState(N - 1, steps)(0), 0.5);
}

TEST_F(CeRti, PrepareFeedbackAndShiftAllocateNothing) {
  VecX x = x0;
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  ASSERT_EQ(rti.feedback(x), RtiStatus::Ok);
  tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 20; ++i) {
    rti.shift();
    rti.prepare();
    x(0) += 0.01;
    rti.feedback(x);
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_EQ(rti.info().status, RtiStatus::Ok);
}

TEST_F(CeRti, BadMeasurementKeepsThePreviousSolution) {
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  const VecX start = rti.controls()[0];
  VecX bad = x0;
  bad(1) = NAN;
  EXPECT_EQ(rti.feedback(bad), RtiStatus::InvalidMeasurement);
  EXPECT_EQ((rti.controls()[0] - start).norm(), 0.0);
  EXPECT_EQ(rti.feedback(x0), RtiStatus::NotPrepared);
  // A measurement 0.5 beyond the wall and still driving on: no input brings it back in time,
  // the QP is infeasible; status, previous controls kept.
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  const VecX behind = (VecX(2) << 1.5, 0.5).finished();
  EXPECT_EQ(rti.feedback(behind), RtiStatus::QpFailed);
  EXPECT_EQ((rti.controls()[0] - start).norm(), 0.0);
}

// Past the wall every QP is infeasible: without relaxation the RTI fails; with it the RTI
// takes a step that does not increase any linearised violation, and allocates nothing.
TEST_F(CeRti, RelaxedQpSteersBackFromBeyondTheWall) {
  ASSERT_EQ(rti.sqp(x0, 50), RtiStatus::Ok);
  const VecX past = (VecX(2) << 1.2, 1.0).finished();  // 0.2 beyond the wall, driving on
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_EQ(rti.feedback(past), RtiStatus::QpFailed);

  RtiOptions o;
  o.relaxInfeasible = true;
  RtiSolver<CeOcp<Cart>> relaxed(p, o);
  ASSERT_TRUE(relaxed.setControls(x0, rti.controls()));
  ASSERT_EQ(relaxed.prepare(), RtiStatus::Ok);
  ASSERT_EQ(relaxed.feedback(past), RtiStatus::Ok);
  EXPECT_TRUE(relaxed.info().relaxed);
  // The relaxed QP solution satisfies lbA' <= A x <= ubA' with the relaxed bounds.
  const DenseQp& qp = relaxed.qp();
  const VecX Ax = qp.A * relaxed.qpSolution().x;
  EXPECT_LE((Ax - qp.ubA).maxCoeff(), 1e-8);
  EXPECT_LE((qp.lbA - Ax).maxCoeff(), 1e-8);
  EXPECT_GE(qp.ubA.minCoeff(), 0.0);  // and the relaxation keeps dU = 0 feasible
  EXPECT_LE(qp.lbA.maxCoeff(), 0.0);
  // It brakes (u1 < 0 decelerates x1).
  EXPECT_LT(relaxed.controls()[0](0), 0.0);
  tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 5; ++i) {
    relaxed.prepare();
    relaxed.feedback(past);
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
}
