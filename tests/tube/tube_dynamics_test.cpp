#include "tubempc/tube/tube_dynamics.hpp"

#include <gtest/gtest.h>

#include "quadrotor/bounder.hpp"
#include "test_util.hpp"
#include "tubempc/integrator/rk4.hpp"

using namespace tubempc;
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using Layout = Dyn::Layout;

namespace {
struct Fixture {
  Quadrotor m;
  QuadrotorBounder b{m};
  Dyn dyn{m, b};
  std::mt19937_64 rng{5};

  void random(Vec<10>& q, Mat<10, 10>& Q, Vec<Dyn::nv>& v) {
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 10; ++i) q(i) = u(rng);
    q(6) *= 0.5;
    q(7) *= 0.5;
    Q = tubempc::testing::randomSpd<10>(rng, 1e-4, 1e-2);
    Mat<3, 10> K;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 10; ++j) K(i, j) = u(rng);
    v = Layout::packControls(1.0 + u(rng) * 0.5, 2.0 + u(rng), Vec<3>(0.1, -0.1, 10.0), K);
  }
};
}  // namespace

TEST(TubeDynamics, SizesOfThePaper) {
  EXPECT_EQ(Dyn::nz, 65);
  EXPECT_EQ(Dyn::nv, 35);
  EXPECT_EQ(Layout::kIndex(2, 9), 34);
}

TEST(TubeDynamics, PhiMatchesTheFormulaTermByTerm) {
  Fixture fx;
  Vec<10> q;
  Mat<10, 10> Q;
  Vec<Dyn::nv> v;
  fx.random(q, Q, v);
  Mat<3, 10> K;
  Layout::unpackK(v, K);
  const double lam = v(0), kap = v(1);
  Mat<10, 10> A, Om, Qdot;
  Mat<10, 3> B;
  linearize(fx.m, q, Vec<3>::Zero().eval(), A, B);
  ASSERT_TRUE(fx.b.omega<double>(q, Q, Om));
  const auto& G = fx.m.system().G;
  const Mat<10, 10> expected = A * Q + Q * A.transpose() - G * K * Q -
                               Q * K.transpose() * G.transpose() + Q / lam +
                               lam * B * fx.m.system().W.Q * B.transpose() + Q / kap + kap * Om;
  ASSERT_TRUE(fx.dyn.phi<double>(q, Q, lam, kap, K, Qdot));
  EXPECT_LT((Qdot - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ((Qdot - Qdot.transpose()).cwiseAbs().maxCoeff(), 0.0);

  // The packed right-hand side carries the same numbers.
  const Vec<Dyn::nz> z = Layout::packState(q, Q);
  Vec<Dyn::nz> zdot;
  ASSERT_TRUE(fx.dyn.rhs<double>(z, v, zdot));
  Vec<10> qdot;
  fx.dyn.centre<double>(q, Vec<3>(v.segment<3>(Layout::kUx)), qdot);
  EXPECT_LT((zdot.head<10>() - qdot).norm(), 1e-14);
  EXPECT_LT((zdot.tail<55>() - packSym<10>(Qdot)).norm(), 1e-12);
}

TEST(TubeDynamics, AutomaticDerivativesMatchFiniteDifferences) {
  // The tube ODE is differentiable through the model and the bounder (needed by the
  // RTI's sensitivities): dual numbers over (z, v) against central differences.
  Fixture fx;
  for (int trial = 0; trial < 3; ++trial) {
    Vec<10> q;
    Mat<10, 10> Q;
    Vec<Dyn::nv> v;
    fx.random(q, Q, v);
    const Vec<Dyn::nz> z = Layout::packState(q, Q);
    constexpr int n = Dyn::nz + Dyn::nv;
    using D = Dual<double, n>;
    Vec<Dyn::nz, D> zd;
    Vec<Dyn::nv, D> vd;
    for (int i = 0; i < Dyn::nz; ++i) zd(i) = D::variable(z(i), i);
    for (int i = 0; i < Dyn::nv; ++i) vd(i) = D::variable(v(i), Dyn::nz + i);
    Vec<Dyn::nz, D> out;
    ASSERT_TRUE(fx.dyn.rhs<D>(zd, vd, out));
    Eigen::VectorXd zv(n);
    zv << z, v;
    auto F = [&](const Eigen::VectorXd& x) {
      Vec<Dyn::nz> r;
      fx.dyn.rhs<double>(Vec<Dyn::nz>(x.head<Dyn::nz>()), Vec<Dyn::nv>(x.tail<Dyn::nv>()), r);
      return Eigen::VectorXd(r);
    };
    const Eigen::MatrixXd J = tubempc::testing::fdJacobian(F, zv, 1e-6);
    double err = 0, scale = 1e-12;
    for (int i = 0; i < Dyn::nz; ++i)
      for (int j = 0; j < n; ++j) {
        err = std::max(err, std::abs(out(i).d[j] - J(i, j)));
        scale = std::max(scale, std::abs(J(i, j)));
      }
    EXPECT_LT(err / scale, 1e-6);
  }
}

TEST(TubeDynamics, ExactTubeStaysPositiveDefiniteFromEpsI) {
  // The forcing terms of Phi are positive semidefinite, so Q(t) stays positive definite
  // (method section 8.1): integrate finely with random bounded gains.
  Fixture fx;
  for (int trial = 0; trial < 5; ++trial) {
    Vec<10> q;
    Mat<10, 10> Q;
    Vec<Dyn::nv> v;
    fx.random(q, Q, v);
    q.segment<2>(6).setZero();
    Vec<Dyn::nz> z = Layout::packState(q, (1e-6 * Mat<10, 10>::Identity()).eval());
    auto F = [&](const Vec<Dyn::nz>& zz, Vec<Dyn::nz>& zd) {
      return fx.dyn.rhs<double>(zz, v, zd);
    };
    for (int s = 0; s < 400; ++s) {
      ASSERT_TRUE(rk4Step<Dyn::nz>(F, z, 5e-4, z));
      Mat<10, 10> S;
      unpackSym<10>(z.tail<55>(), S);
      Eigen::SelfAdjointEigenSolver<Mat<10, 10>> es(S);
      ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "step " << s;
    }
  }
}

TEST(TubeDynamics, StructuredLinearizationKeepsRhs) {
  // rhs<double> linearises by the structured linearisation (model/linearization.hpp): the
  // kernel on linearize()'s A, B, fx gives the same zdot (A, B may differ in the sign of a
  // zero only, and the kernel skips exact zeros).
  Fixture fx;
  for (int trial = 0; trial < 20; ++trial) {
    Vec<10> q;
    Mat<10, 10> Q, Om, A;
    Vec<Dyn::nv> v;
    fx.random(q, Q, v);
    const Vec<Dyn::nz> z = Layout::packState(q, Q);
    Vec<Dyn::nz> zdot, ref;
    ASSERT_TRUE(fx.dyn.rhs<double>(z, v, zdot));
    Mat<10, 3> B;
    Vec<10> f;
    linearize(fx.m, q, fx.m.system().W.q, A, B, &f);
    ASSERT_TRUE(fx.b.omega<double>(q, Q, Om));
    Dyn::Terms<double> t;
    fx.dyn.rate<double>(f, A, B, Om, Q, v, ref, t);
    EXPECT_EQ(zdot, ref);
  }
}
