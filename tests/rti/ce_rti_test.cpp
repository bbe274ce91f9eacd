#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "quadrotor/instances.hpp"  // the shared instances
#include "quadrotor/settings.hpp"
#include "quadrotor/task.hpp"
#include "tubempc/rti/rti_solver.hpp"

using namespace tubempc;

namespace {
// Certainty-equivalent MPC of the paper's quadrotor, started at hover from x0.
class CeRti : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(rti.setControls(task.x0, std::vector<VecX>(6, VecX(m.hoverInput()))));
  }
  Quadrotor m;
  QuadrotorTask task;
  CeOcp<Quadrotor> p{m, quadrotorCeSettings(m)};
  RtiSolver<CeOcp<Quadrotor>> rti{p};
};
}  // namespace

TEST_F(CeRti, SqpConvergesAndKeepsTheWallAtEveryNode) {
  const RtiStatus st = rti.sqp(task.x0, 50);
  ASSERT_EQ(st, RtiStatus::Ok) << to_string(st);
  EXPECT_LT(rti.iterations(), 50);
  EXPECT_LT(rti.info().stepNorm, 1e-9);
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  for (int k = 0; k < 6; ++k) {
    for (int s = 0; s <= 3; ++s) EXPECT_LE(rti.nodeState(k, s)(0), 4.0 + 1e-7);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(rti.controls()[k](i), m.system().U.hi(i) + 1e-9);
      EXPECT_GE(rti.controls()[k](i), m.system().U.lo(i) - 1e-9);
    }
  }
  // It moves toward the reference: the first pitch command is positive (x1: 0 -> 3).
  EXPECT_GT(rti.controls()[0](0), 0.0);
}

TEST_F(CeRti, PrepareFeedbackAndShiftAllocateNothing) {
  VecX x = task.x0;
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
  VecX bad = task.x0;
  bad(2) = NAN;
  EXPECT_EQ(rti.feedback(bad), RtiStatus::InvalidMeasurement);
  EXPECT_EQ((rti.controls()[0] - m.hoverInput()).norm(), 0.0);
  EXPECT_EQ(rti.feedback(task.x0), RtiStatus::NotPrepared);
  // A measurement behind the wall makes the QP infeasible: status, previous controls kept.
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  VecX behind = task.x0;
  behind(0) = 4.5;
  EXPECT_EQ(rti.feedback(behind), RtiStatus::QpFailed);
  EXPECT_EQ((rti.controls()[0] - m.hoverInput()).norm(), 0.0);
}

// Past the wall every QP is infeasible: without relaxation the RTI fails; with it the RTI
// takes a step that does not increase any linearised violation, and allocates nothing.
TEST_F(CeRti, RelaxedQpSteersBackFromBeyondTheWall) {
  ASSERT_EQ(rti.sqp(task.x0, 50), RtiStatus::Ok);
  VecX past = task.x0;
  past(0) = 4.2;  // 0.2 m beyond the wall, flying towards it
  past(3) = 1.0;
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_EQ(rti.feedback(past), RtiStatus::QpFailed);

  RtiOptions o;
  o.relaxInfeasible = true;
  RtiSolver<CeOcp<Quadrotor>> relaxed(p, o);
  ASSERT_TRUE(relaxed.setControls(task.x0, rti.controls()));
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
  // It pitches away from the wall (u1 < 0 decelerates x1).
  EXPECT_LT(relaxed.controls()[0](0), 0.0);
  tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 5; ++i) {
    relaxed.prepare();
    relaxed.feedback(past);
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
}
