// The robust invariant set (docs/invariant.md): the LMI against a closed form, the quadrotor's
// set verified in double precision and by simulation under adversarial disturbances, and the
// checks shown able to fail.
#include <gtest/gtest.h>

#include "quadrotor/bounder.hpp"
#include "tubempc/sim/invariant_sim.hpp"

namespace tubempc {
namespace {

// The LMI of x' = a x + w + u in 1-D, with input radius r and no state constraint.
InvariantLmi scalarLmi(double a, double s, double M0, double r) {
  InvariantLmi p;
  p.A = MatXX::Constant(1, 1, a);
  p.G = MatXX::Constant(1, 1, 1.0);
  p.M0 = MatXX::Constant(1, 1, M0);
  p.s = s;
  p.r = VecX::Constant(1, r);
  p.C = MatXX(1, 0);
  p.d = VecX(0);
  return p;
}

// x' = a x + w + u in 1-D: Phi = (2a + s) Q - 2Y + M0 <= 0 and Y^2 / Q <= r^2 give the smallest
// Q at the smaller root of (2a + s) t^2 - 2 r t + M0 = 0, t = sqrt(Q). The Schur block's
// off-diagonal entry is Y, so a wrong packing convention moves the answer.
TEST(InvariantLmi, ScalarCaseMatchesTheClosedForm) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  const double a = 0.5, s = 1.0, M0 = 0.2, r = 1.0;
  const LmiSolution sol = solveInvariantLmi(scalarLmi(a, s, M0, r));
  ASSERT_EQ(sol.status, LmiStatus::Ok);
  const double c2 = 2 * a + s, t = (r - std::sqrt(r * r - c2 * M0)) / c2;
  EXPECT_NEAR(sol.Q(0, 0), t * t, 1e-6);
  EXPECT_NEAR(sol.Y(0, 0), r * t, 1e-5);  // the input bound is active
}

// With the shape S = 1 the program maximises Q instead: the larger root of the same quadratic.
TEST(InvariantLmi, ScalarLargestSetIsTheLargerRoot) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  const double a = 0.5, s = 1.0, M0 = 0.2, r = 1.0;
  InvariantLmi p = scalarLmi(a, s, M0, r);
  p.S = MatXX::Constant(1, 1, 1.0);
  const LmiSolution sol = solveInvariantLmi(p);
  ASSERT_EQ(sol.status, LmiStatus::Ok);
  const double c2 = 2 * a + s, t = (r + std::sqrt(r * r - c2 * M0)) / c2;
  EXPECT_NEAR(sol.Q(0, 0), t * t, 1e-5);
  EXPECT_NEAR(sol.t, t * t, 1e-5);
  // A cap below it binds: the program stops at tMax.
  p.tMax = 0.5;
  const LmiSolution capped = solveInvariantLmi(p);
  ASSERT_EQ(capped.status, LmiStatus::Ok);
  EXPECT_NEAR(capped.t, 0.5, 1e-5);
}

TEST(InvariantLmi, InfeasibleDataIsAStatusNotAnAnswer) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  // M0 so large that no Q with Y^2 <= r^2 Q cancels it: the discriminant is negative.
  EXPECT_NE(solveInvariantLmi(scalarLmi(0.5, 1.0, 5.0, 1.0)).status, LmiStatus::Ok);
}

struct QuadrotorSet : ::testing::Test {
  static void SetUpTestSuite() {
    InvariantSetOptions o;
    o.grid = 5;  // the command's default is 7: the same optimum here, in a third of the time
    o.radii = {0.05};
    o.refine = 4;
    set = computeInvariantSet(m(), QuadrotorBounder(m()), xref(), o);
  }
  static Vec<10> xref() { return (Vec<10>() << 3, 3, 10, 0, 0, 0, 0, 0, 0, 0).finished(); }
  static const Quadrotor& m() {
    static const Quadrotor q{QuadrotorParams{}};
    return q;
  }
  static inline InvariantSet<10, 3> set;
};

TEST_F(QuadrotorSet, IsFoundAndVerifiedInDoublePrecision) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  ASSERT_EQ(set.status, InvariantStatus::Ok) << to_string(set.status);
  EXPECT_NEAR(set.uref(2), m().params().g / m().params().kT, 1e-12);  // hover thrust
  EXPECT_NEAR(set.uref(0), 0, 1e-12);
  // Re-check independently of the search's bookkeeping.
  const InvariantCheck c = checkInvariantSet(m(), QuadrotorBounder(m()), set.xref, set.uref, set.Q,
                                             set.K, set.lambda, set.kappa);
  EXPECT_TRUE(c.ok());
  EXPECT_LE(c.maxEigPhi, 0);
  EXPECT_GE(c.inputMarginMin, 0);
  EXPECT_GE(c.stateMarginMin, 0);                    // x1 + sqrt(Q_11) <= 4 at x_ref
  EXPECT_LE(set.Q(6, 6), 0.05 * 0.05 * (1 + 1e-6));  // the radius the bound on Omega assumed
  EXPECT_GT(set.verified, 0);
  EXPECT_LE(set.verified, set.lmis);
}

TEST_F(QuadrotorSet, HoldsFromItsBoundaryUnderAdversarialAndBoundaryDisturbances) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  ASSERT_EQ(set.status, InvariantStatus::Ok);
  for (bool adversarial : {true, false}) {
    InvariantSimOptions o;
    o.adversarial = adversarial;
    o.starts = 20;
    o.duration = 1.0;
    const InvariantSimResult r = simulateInvariantSet(m(), set, o);
    EXPECT_TRUE(r.finite);
    EXPECT_LE(r.maxRatio, 1 + 1e-6) << "adversarial " << adversarial;
    EXPECT_GE(r.maxRatio, 1 - 1e-9);  // the starts are on the boundary
    EXPECT_EQ(r.inputViolations, 0);
  }
}

// The exit measurement can fail: disturbances 1.5 times outside W push the state out.
TEST_F(QuadrotorSet, DisturbancesOutsideWLeaveTheSetAndAreSeen) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  ASSERT_EQ(set.status, InvariantStatus::Ok);
  InvariantSimOptions o;
  o.scale = 1.5;
  o.starts = 10;
  o.duration = 1.0;
  EXPECT_GT(simulateInvariantSet(m(), set, o).maxRatio, 1.2);
}

// The double-precision check can fail: the same set for a W with 4 times the semi-axes.
TEST_F(QuadrotorSet, CheckRejectsTheSetForALargerDisturbanceSet) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  ASSERT_EQ(set.status, InvariantStatus::Ok);
  QuadrotorParams big = m().params();
  big.Qw *= 16.0;
  const Quadrotor mb(big);
  const InvariantCheck c = checkInvariantSet(mb, QuadrotorBounder(mb), set.xref, set.uref, set.Q,
                                             set.K, set.lambda, set.kappa);
  EXPECT_GT(c.maxEigPhi, 0);
  EXPECT_FALSE(c.ok());
  // And a gain that leaves the input box: twice K breaks (7) where the margin is tight.
  const InvariantCheck c2 = checkInvariantSet(m(), QuadrotorBounder(m()), set.xref, set.uref, set.Q,
                                              (2.0 * set.K).eval(), set.lambda, set.kappa);
  EXPECT_LT(c2.inputMarginMin, 0);
}

TEST(InvariantSet, ATargetThatIsNoEquilibriumOrPastTheWallIsReported) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  const Quadrotor m;
  Vec<10> x = Vec<10>::Zero();
  x(3) = 1.0;  // moving at 1 m/s: x1' = 1 has no input
  EXPECT_EQ(computeInvariantSet(m, QuadrotorBounder(m), x).status, InvariantStatus::NotEquilibrium);
  x(3) = 0.0;
  x(0) = 5.0;  // hovering past the wall x1 <= 4
  EXPECT_EQ(computeInvariantSet(m, QuadrotorBounder(m), x).status,
            InvariantStatus::OutsideConstraints);
}

}  // namespace
}  // namespace tubempc
