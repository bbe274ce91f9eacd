// The state-dependent input gain G(x) (method section 11) on the planar VTOL aircraft
// (models/pvtol/): every new derivative against finite differences (A_u, the nominal dynamics'
// Jacobian, the tube ODE's dual Jacobian), the boundary law with G(x) against the linear law
// it must beat, and the constant-G special case unchanged by the generic functions.
#include "pvtol/pvtol.hpp"

#include <gtest/gtest.h>

#include <random>

#include "quadrotor/quadrotor.hpp"
#include "test_util.hpp"
#include "tubempc/control/boundary_feedback.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/equilibrium.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/tube/auto_bounder.hpp"
#include "tubempc/tube/dual_tube_jacobian.hpp"
#include "tubempc/tube/tube_dynamics.hpp"

using namespace tubempc;
using tubempc::testing::fdJacobian;

namespace {

using Dyn = TubeDynamics<Pvtol, AutoBounder<Pvtol>>;
using Layout = Dyn::Layout;

Vec<6> randomState(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Vec<6> x;
  for (int i = 0; i < 6; ++i) x(i) = u(rng);
  x(2) *= 0.6;  // roll within +-0.6 rad
  return x;
}

// The pvtol with a nonzero constant G beside its G(x): a model error that would be ignored.
struct PvtolWithConstantG {
  static constexpr int nx = 6, nu = 2, nw = 2;
  static constexpr const char* kName = "pvtol-with-G";
  PvtolWithConstantG() : sys(p.system()) { sys.G(4, 0) = 1.0; }
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    p.f<T>(x, w, out);
  }
  template <class T>
  void inputGain(const Vec<nx, T>& x, Mat<nx, nu, T>& G) const {
    p.inputGain<T>(x, G);
  }
  const SystemData<nx, nu, nw>& system() const { return sys; }
  Pvtol p;
  SystemData<nx, nu, nw> sys;
};

}  // namespace

TEST(Pvtol, AConstantGBesideTheStatesGainIsRejected) {
  const PvtolWithConstantG bad;
  static_assert(StateInputGain<PvtolWithConstantG>);
  EXPECT_NO_THROW(checkStateGain(Pvtol()));
  try {
    checkStateGain(bad);
    ADD_FAILURE() << "a nonzero SystemData::G beside inputGain was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("pvtol-with-G.G"), std::string::npos) << e.what();
  }
  // Where tubes and OCPs are built.
  const AutoBounder<PvtolWithConstantG> bounder(bad);
  EXPECT_THROW((TubeDynamics<PvtolWithConstantG, AutoBounder<PvtolWithConstantG>>(bad, bounder)),
               InvalidInput);
  CeOcpSettings s;
  s.xref = VecX::Zero(6);
  s.uref = VecX::Zero(2);
  s.Pdiag = VecX::Ones(6);
  s.Rdiag = VecX::Ones(2);
  EXPECT_THROW(CeOcp<PvtolWithConstantG>(bad, s), InvalidInput);
}

TEST(Pvtol, TheGainTurnsWithTheRollAndHoverIsTheEquilibrium) {
  const Pvtol m;
  Mat<6, 2> G;
  inputGain<Pvtol, double>(m, Vec<6>::Zero(), G);
  EXPECT_EQ(G(4, 0), 1.0);  // thrust straight up at theta = 0
  EXPECT_EQ(m.system().G, (Mat<6, 2>::Zero()));
  Vec<6> x = Vec<6>::Zero();
  x(2) = 0.5;
  inputGain<Pvtol, double>(m, x, G);
  EXPECT_DOUBLE_EQ(G(3, 0), -std::sin(0.5));
  const Vec<6> xref = (Vec<6>() << 1.0, 0, 0, 0, 0, 0).finished();
  const Vec<2> u = equilibriumInput(m, xref);
  EXPECT_NEAR(u(0), 9.81, 1e-12);
  EXPECT_NEAR(u(1), 0.0, 1e-12);
  EXPECT_LT(equilibriumResidual(m, xref, u), 1e-12);
  EXPECT_THROW(Pvtol(PvtolParams{.thrustMax = 5.0}), InvalidInput);  // cannot hover
}

// A_u = d/dx (f + G(x) u) and G(x) of fieldJacobianX, and [A_u G(x)] of nominalDynamics.
TEST(Pvtol, FieldJacobianAndNominalDynamicsMatchFiniteDifferences) {
  const Pvtol m;
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec<6> x = randomState(rng);
    const Vec<2> u(9.81 + 3 * std::uniform_real_distribution<double>(-1, 1)(rng), 2.0);
    Mat<6, 6> A;
    Mat<6, 2> G, Gx;
    Vec<6> fx;
    fieldJacobianX<Pvtol, double>(m, x, u, m.system().W.q, A, G, fx);
    const auto F = [&](const Eigen::VectorXd& xx) {
      Vec<6> out;
      fieldRhs<Pvtol, double>(m, Vec<6>(xx), u, m.system().W.q, out);
      return Eigen::VectorXd(out);
    };
    EXPECT_LT((A - fdJacobian(F, x)).cwiseAbs().maxCoeff(), 1e-7);
    inputGain<Pvtol, double>(m, x, Gx);
    EXPECT_EQ(G, Gx);
    EXPECT_LT((fx - F(x)).norm(), 1e-14);
    // The OCP's dynamics: J = [A_u G(x)], checked in x and u together.
    VecX xdot;
    MatXX J(6, 8);
    ASSERT_TRUE(nominalDynamics(m, VecX(x), VecX(u), xdot, &J));
    const auto Fxu = [&](const Eigen::VectorXd& xu) {
      VecX out;
      nominalDynamics(m, VecX(xu.head(6)), VecX(xu.tail(2)), out, nullptr);
      return out;
    };
    Eigen::VectorXd xu(8);
    xu << x, u;
    EXPECT_LT((J - fdJacobian(Fxu, xu)).cwiseAbs().maxCoeff(), 1e-7);
  }
}

// The tube ODE's Jacobian for a G(x) (tube/dual_tube_jacobian.hpp) against central differences
// of rhs<double>, with Omega depending on u_x and K; zdot is rhs<double>'s bit for bit.
TEST(Pvtol, TubeJacobianMatchesFiniteDifferences) {
  const Pvtol m;
  const Dyn dyn(m, AutoBounder<Pvtol>(m));
  const DualTubeJacobian<Dyn> jac(dyn);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 5; ++trial) {
    const Vec<6> q = randomState(rng);
    const Mat<6, 6> Q = tubempc::testing::randomSpd<6>(rng, 1e-3, 2e-2);
    Mat<2, 6> K;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 6; ++j) K(i, j) = 2 * u(rng);
    const Vec<2> ux(9.81 + 2 * u(rng), u(rng));
    const Vec<Dyn::nz> z = Layout::packState(q, Q);
    const Vec<Dyn::nv> v = Layout::packControls(0.5 + u(rng) * 0.2, 20.0 + 5 * u(rng), ux, K);
    Vec<Dyn::nz> zdot, zref;
    Eigen::MatrixXd J(Dyn::nz, Dyn::nz + Dyn::nv);
    ASSERT_TRUE(jac.eval(z, v, zdot, J));
    ASSERT_TRUE(dyn.rhs<double>(z, v, zref));
    EXPECT_EQ(zdot, zref);
    const auto F = [&](const Eigen::VectorXd& zv) {
      Vec<Dyn::nz> out;
      EXPECT_TRUE(
          dyn.rhs<double>(Vec<Dyn::nz>(zv.head(Dyn::nz)), Vec<Dyn::nv>(zv.tail(Dyn::nv)), out));
      return Eigen::VectorXd(out);
    };
    Eigen::VectorXd zv(Dyn::nz + Dyn::nv);
    zv << z, v;
    const Eigen::MatrixXd Jfd = fdJacobian(F, zv, 1e-7);
    const double scale = 1.0 + J.cwiseAbs().maxCoeff();
    EXPECT_LT((J - Jfd).cwiseAbs().maxCoeff() / scale, 1e-5);
    // Omega depends on the gain: the columns of K are not those of the constant-G formula.
    EXPECT_GT(J.col(Dyn::nz + Layout::kIndex(0, 2)).cwiseAbs().maxCoeff(), 0.0);
  }
}

// The boundary law with G(x): on the boundary of E(q, Q) it stays in E(u_x, K Q K^T) and makes
// the rate of (x - q)^T Q^-1 (x - q) no larger than the linear law u_x - K (x - q) does
// (the argument of method section 11). The constant-G law with G(q) does worse than the law
// with G(x) at some states: the rate check tells the two apart.
TEST(Pvtol, BoundaryLawWithTheStatesGainBeatsTheLinearLaw) {
  const Pvtol m;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n01;
  int worseWithGq = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Vec<6> q = randomState(rng);
    const Mat<6, 6> Q = tubempc::testing::randomSpd<6>(rng, 0.05, 0.5);
    Mat<2, 6> K;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 6; ++j) K(i, j) = n01(rng);
    const Vec<2> ux(9.81, 0.0);
    Mat<6, 2> Gq, Gx;
    inputGain<Pvtol, double>(m, q, Gq);
    FeedbackSample<6, 2> s;
    ASSERT_TRUE((prepareFeedback<6, 2>(q, Q, ux, K, Gq, s)));
    Vec<6> a;
    for (int i = 0; i < 6; ++i) a(i) = n01(rng);
    const Vec<6> x = q + ellipsoidFactor<6>(Q) * (a / a.norm());  // on the boundary
    inputGain<Pvtol, double>(m, x, Gx);
    const Vec<6> g = Q.llt().solve(x - q);
    Vec<2> u, uq;
    ASSERT_EQ((muWithGain<6, 2>(s, Q, x, Gx, u)), MuStatus::Boundary);
    const Vec<2> d = u - ux;
    EXPECT_LE(d.dot(s.M.llt().solve(d)), 1.0 + 1e-9);  // in E(u_x, M)
    const Vec<2> ulin = ux - K * (x - q);
    // The u-dependent part of the rate: 2 g^T G(x) u.
    EXPECT_LE(g.dot(Gx * u), g.dot(Gx * ulin) + 1e-9);
    mu<6, 2>(s, x, uq);  // the constant-G law with G(q)
    if (g.dot(Gx * uq) > g.dot(Gx * u) + 1e-6) ++worseWithGq;
  }
  EXPECT_GT(worseWithGq, 0);
}

// A constant-G model through the generic functions: fieldRhs is evalRhs, inputGain its G,
// linearizeField linearize with that G.
TEST(ConstantGain, TheGenericFieldIsTheConstantGCase) {
  const Quadrotor m;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Vec<10> x;
  for (int i = 0; i < 10; ++i) x(i) = u(rng);
  const Vec<3> uu(0.1, -0.1, 9.0);
  Vec<10> a, b;
  evalRhs(m, x, uu, m.system().W.q, a);
  fieldRhs<Quadrotor, double>(m, x, uu, m.system().W.q, b);
  EXPECT_LT((a - b).norm(), 1e-14);
  Mat<10, 10> A, A2;
  Mat<10, 3> Bw, Bw2;
  Mat<10, 3> G;
  linearize(m, x, m.system().W.q, A, Bw);
  linearizeField(m, x, uu, m.system().W.q, A2, Bw2, G);
  EXPECT_EQ(A, A2);
  EXPECT_EQ(G, m.system().G);
  static_assert(!StateInputGain<Quadrotor>);
}
