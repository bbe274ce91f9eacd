// The RK4 integrator and its sensitivities on a small nonlinear system of the test's own: the
// sensitivities are the exact derivatives of the discrete integrator (finite differences of the
// same integrator, 1e-6 relative), the integrator converges with order 4, and a fixed sparsity
// pattern gives the scan's numbers or is caught. The quadrotor's 65-state tube ODE is checked
// the same way in tests/tube/tube_sensitivity_test.cpp.
#include "tubempc/integrator/rk4_sensitivity.hpp"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cmath>

#include "sensitivity_check.hpp"

using namespace tubempc;

namespace {

// A damped pendulum (x0, x1) driven by a third state with a cubic decay and a bilinear input:
//   x0' = x1,  x1' = -sin x0 - 0.3 x1 + x1 x2 + u0,  x2' = -x2^3 + x0 u1,
// with its Jacobian [f_x f_u] by hand. Zeros in f_x: (0,0), (0,2), (2,1).
constexpr int kNx = 3, kNu = 2;

bool small(const VecX& x, const VecX& u, VecX& xd, MatXX* J) {
  xd(0) = x(1);
  xd(1) = -std::sin(x(0)) - 0.3 * x(1) + x(1) * x(2) + u(0);
  xd(2) = -x(2) * x(2) * x(2) + x(0) * u(1);
  if (J) {
    J->setZero();
    (*J)(0, 1) = 1;
    (*J)(1, 0) = -std::cos(x(0));
    (*J)(1, 1) = -0.3 + x(2);
    (*J)(1, 2) = x(1);
    (*J)(1, 3) = 1;
    (*J)(2, 0) = u(1);
    (*J)(2, 2) = -3 * x(2) * x(2);
    (*J)(2, 4) = x(0);
  }
  return true;
}

const VecX kX0 = (VecX(kNx) << 0.7, -0.4, 0.5).finished();
const VecX kU = (VecX(kNu) << 0.3, -0.8).finished();

}  // namespace

TEST(Rk4Sensitivity, SmallSystemMatchesFiniteDifferences) {
  tubempc::testing::checkSensitivities(small, kNx, kNu, kX0, kU, 0.1, 5, 1e-6);
}

// ...and the check can fail: a Jacobian with one entry wrong is caught.
TEST(Rk4Sensitivity, AWrongJacobianEntryIsCaught) {
  const auto wrong = [](const VecX& x, const VecX& u, VecX& xd, MatXX* J) {
    small(x, u, xd, J);
    if (J) (*J)(1, 2) *= 1.01;
    return true;
  };
  EXPECT_NONFATAL_FAILURE(tubempc::testing::checkSensitivities(wrong, kNx, kNu, kX0, kU, 0.1, 5, 1e-6),
                          "rel");
}

TEST(Rk4Sensitivity, FourthOrderConvergence) {
  // Halving h divides the error by about 16 (against a fine reference).
  Rk4Sensitivity rk(kNx, kNu);
  auto run = [&](int n) {
    VecX x = kX0;
    for (int i = 0; i < n; ++i) rk.step(small, x, kU, 2.0 / n);
    return x;
  };
  const VecX ref = run(4096);
  const double e1 = (run(16) - ref).norm(), e2 = (run(32) - ref).norm();
  EXPECT_NEAR(e1 / e2, 16.0, 2.0);
}

// A fixed pattern of F_x gives the scan's sensitivities bit for bit when it covers every
// nonzero (here: all of F_x, the densest superset, and the exact pattern), and a pattern that
// misses one is caught by verifyNext() and the scan takes over (same result again).
TEST(Rk4Sensitivity, FixedPatternEqualsTheScanAndAWrongOneIsCaught) {
  auto integrate = [&](Rk4Sensitivity& rk, VecX& x, Rk4Sensitivity::RowMat& X) {
    x = kX0;
    X = Rk4Sensitivity::RowMat::Zero(kNx, kNx + kNu);
    X.leftCols(kNx).setIdentity();
    rk.verifyNext();
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(rk.step(small, x, X, kU, 0.05));
  };
  VecX xd(kNx);
  MatXX J = MatXX::Zero(kNx, kNx + kNu);
  ASSERT_TRUE(small(kX0, kU, xd, &J));
  const MatXX exact = (J.array() != 0).cast<double>().matrix();
  MatXX missing = exact;
  missing(1, 2) = 0;  // x1' depends on x2
  Rk4Sensitivity scan(kNx, kNu), dense(kNx, kNu), tight(kNx, kNu), wrong(kNx, kNu);
  dense.setPattern(MatXX::Ones(kNx, kNx + kNu));
  tight.setPattern(exact);
  wrong.setPattern(missing);
  VecX xa, xb, xc, xt;
  Rk4Sensitivity::RowMat Xa, Xb, Xc, Xt;
  integrate(scan, xa, Xa);
  integrate(dense, xb, Xb);
  integrate(tight, xt, Xt);
  integrate(wrong, xc, Xc);
  EXPECT_TRUE(dense.fixedPattern());
  EXPECT_FALSE(dense.patternViolated());
  EXPECT_TRUE(tight.fixedPattern());
  EXPECT_EQ(xa, xb);
  EXPECT_EQ(Xa, Xb);
  EXPECT_EQ(Xa, Xt);
  EXPECT_TRUE(wrong.patternViolated());
  EXPECT_FALSE(wrong.fixedPattern());
  EXPECT_EQ(Xa, Xc);
  // The column-major interface integrates through a row-major copy: the same numbers.
  VecX x = kX0;
  MatXX X = MatXX::Zero(kNx, kNx + kNu);
  X.leftCols(kNx).setIdentity();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(scan.step(small, x, X, kU, 0.05));
  EXPECT_EQ(MatXX(Xa), X);
}
