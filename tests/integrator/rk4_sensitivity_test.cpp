// The RK4 sensitivities are the exact derivatives of the discrete integrator: they must
// agree with central finite differences of the same integrator (1e-6 relative).
#include "tubempc/integrator/rk4_sensitivity.hpp"

#include <gtest/gtest.h>

#include "quadrotor/bounder.hpp"
#include "quadrotor/instances.hpp"  // the shared instances
#include "test_util.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/ocp/tube_ocp.hpp"

using namespace tubempc;

namespace {
template <class Prob>
void checkSensitivities(const Prob& p, const VecX& x0, const VecX& u, double h, int steps,
                        double tol) {
  const int nx = p.dims().nx, nu = p.dims().nu;
  auto dyn = [&](const VecX& x, const VecX& uu, VecX& xd, MatXX* J) {
    return p.dynamics(x, uu, xd, J);
  };
  Rk4Sensitivity rk(nx, nu);
  VecX x = x0;
  MatXX X = MatXX::Zero(nx, nx + nu);
  X.leftCols(nx).setIdentity();
  for (int s = 0; s < steps; ++s) ASSERT_TRUE(rk.step(dyn, x, X, u, h));
  auto flow = [&](const Eigen::VectorXd& xu) {
    VecX xx = xu.head(nx);
    const VecX uu = xu.tail(nu);
    for (int s = 0; s < steps; ++s) rk.step(dyn, xx, uu, h);
    return Eigen::VectorXd(xx);
  };
  Eigen::VectorXd xu(nx + nu);
  xu << x0, u;
  EXPECT_LT((flow(xu) - x).norm(), 1e-12 * (1 + x.norm()));  // same integrator
  const MatXX F = tubempc::testing::fdJacobian(flow, xu, 1e-6);
  const double rel = (F - X).cwiseAbs().maxCoeff() / std::max(1.0, F.cwiseAbs().maxCoeff());
  EXPECT_LT(rel, tol);
}
}  // namespace

TEST(Rk4Sensitivity, QuadrotorMatchesFiniteDifferences) {
  Quadrotor m;
  CeOcpSettings s;
  s.xref = VecX::Zero(10);
  s.uref = m.hoverInput();
  s.Pdiag = VecX::Ones(10);
  s.Rdiag = VecX::Ones(3);
  CeOcp<Quadrotor> p(m, s);
  VecX x = VecX::LinSpaced(10, -0.3, 0.4);
  VecX u(3);
  u << 0.1, -0.2, 11.0;
  checkSensitivities(p, x, u, 0.2 / 3, 3, 1e-6);
}

TEST(Rk4Sensitivity, TubeMatchesFiniteDifferences) {
  using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
  Quadrotor m;
  QuadrotorBounder b(m);
  TubeOcpSettings s;
  s.xref = VecX::Zero(10);
  s.uref = m.hoverInput();
  s.Pdiag = VecX::Ones(10);
  s.Rdiag = VecX::Ones(3);
  TubeOcp<Dyn> p(Dyn(m, b), s);
  std::mt19937_64 rng(3);
  const Mat<10, 10> Q = tubempc::testing::randomSpd<10>(rng, 1e-4, 1e-2);
  Vec<10> q = Vec<10>::LinSpaced(-0.3, 0.3);
  const VecX z = Dyn::Layout::packState(q, Q);
  Mat<3, 10> K = 0.3 * Mat<3, 10>::Random();
  const VecX v = Dyn::Layout::packControls(0.8, 5.0, Vec<3>(0.05, -0.05, 10.0), K);
  checkSensitivities(p, z, v, 0.2 / 3, 3, 1e-6);
}

namespace {
// The quadrotor's certainty-equivalent OCP with unit weights (its dynamics are what is tested).
CeOcp<Quadrotor> quadrotorCe(const Quadrotor& m) {
  CeOcpSettings s;
  s.xref = VecX::Zero(10);
  s.uref = m.hoverInput();
  s.Pdiag = VecX::Ones(10);
  s.Rdiag = VecX::Ones(3);
  return CeOcp<Quadrotor>(m, s);
}
}  // namespace

TEST(Rk4Sensitivity, FourthOrderConvergence) {
  // Halving h divides the error by about 16 (against a fine reference).
  Quadrotor m;
  const CeOcp<Quadrotor> p = quadrotorCe(m);
  auto dyn = [&](const VecX& x, const VecX& uu, VecX& xd, MatXX* J) {
    return p.dynamics(x, uu, xd, J);
  };
  Rk4Sensitivity rk(10, 3);
  VecX x0 = VecX::Zero(10);
  x0(6) = 0.5;
  x0(9) = 2.0;
  const VecX u = m.hoverInput() + Vec<3>(0.3, -0.3, 1.0);
  auto run = [&](int n) {
    VecX x = x0;
    for (int i = 0; i < n; ++i) rk.step(dyn, x, u, 1.0 / n);
    return x;
  };
  const VecX ref = run(4096);
  const double e1 = (run(16) - ref).norm(), e2 = (run(32) - ref).norm();
  EXPECT_NEAR(e1 / e2, 16.0, 2.0);
}

// A fixed pattern of F_x gives the scan's sensitivities bit for bit when it covers every
// nonzero (here: all of F_x, the densest superset), and a pattern that misses one is caught
// by verifyNext() and the scan takes over (same result again).
TEST(Rk4Sensitivity, FixedPatternEqualsTheScanAndAWrongOneIsCaught) {
  Quadrotor m;
  const CeOcp<Quadrotor> p = quadrotorCe(m);
  auto dyn = [&](const VecX& x, const VecX& uu, VecX& xd, MatXX* J) {
    return p.dynamics(x, uu, xd, J);
  };
  const VecX x0 = VecX::LinSpaced(10, -0.3, 0.4);
  VecX u(3);
  u << 0.1, -0.2, 11.0;
  auto integrate = [&](Rk4Sensitivity& rk, VecX& x, Rk4Sensitivity::RowMat& X) {
    x = x0;
    X = Rk4Sensitivity::RowMat::Zero(10, 13);
    X.leftCols(10).setIdentity();
    rk.verifyNext();
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(rk.step(dyn, x, X, u, 0.05));
  };
  Rk4Sensitivity scan(10, 3), dense(10, 3), wrong(10, 3);
  dense.setPattern(MatXX::Ones(10, 13));
  VecX xd(10);
  MatXX J = MatXX::Zero(10, 13);
  ASSERT_TRUE(p.dynamics(x0, u, xd, &J));
  MatXX missing = (J.array() != 0).cast<double>().matrix();
  int r = 0;
  while (missing.row(r).head(10).isZero()) ++r;
  for (int c = 0; c < 10; ++c)
    if (missing(r, c) != 0) {
      missing(r, c) = 0;
      break;
    }
  wrong.setPattern(missing);
  VecX xa, xb, xc;
  Rk4Sensitivity::RowMat Xa, Xb, Xc;
  integrate(scan, xa, Xa);
  integrate(dense, xb, Xb);
  integrate(wrong, xc, Xc);
  EXPECT_TRUE(dense.fixedPattern());
  EXPECT_FALSE(dense.patternViolated());
  EXPECT_EQ(xa, xb);
  EXPECT_EQ(Xa, Xb);
  EXPECT_TRUE(wrong.patternViolated());
  EXPECT_FALSE(wrong.fixedPattern());
  EXPECT_EQ(Xa, Xc);
  // The column-major interface integrates through a row-major copy: the same numbers.
  VecX x = x0;
  MatXX X = MatXX::Zero(10, 13);
  X.leftCols(10).setIdentity();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(scan.step(dyn, x, X, u, 0.05));
  EXPECT_EQ(MatXX(Xa), X);
}
