#include "quadrotor/quadrotor.hpp"

#include <gtest/gtest.h>

#include <random>

#include "test_util.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/model/derivatives.hpp"

using namespace tubempc;
using tubempc::testing::fdJacobian;

namespace {
Vec<10> randomState(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec<10> x;
  for (int i = 0; i < 10; ++i) x(i) = u(rng);
  return x;
}
}  // namespace

TEST(Quadrotor, HoverIsEquilibrium) {
  Quadrotor m;
  Vec<10> x = Vec<10>::Zero();
  x(0) = 1.0;
  x(2) = 10.0;
  Vec<10> xdot;
  evalRhs(m, x, m.hoverInput(), Vec<3>::Zero().eval(), xdot);
  EXPECT_LT(xdot.norm(), 1e-12);
}

TEST(Quadrotor, SystemDataMatchesTableI) {
  Quadrotor m;
  const auto& s = m.system();
  EXPECT_DOUBLE_EQ(s.G(5, 2), 0.91);
  EXPECT_DOUBLE_EQ(s.G(8, 0), 10.0);
  EXPECT_DOUBLE_EQ(s.G(9, 1), 10.0);
  EXPECT_DOUBLE_EQ(s.G.cwiseAbs().sum(), 0.91 + 20.0);
  EXPECT_DOUBLE_EQ(s.U.hi(0), M_PI / 9);
  EXPECT_DOUBLE_EQ(s.U.lo(1), -M_PI / 9);
  EXPECT_DOUBLE_EQ(s.U.hi(2), 2 * 9.8);
  EXPECT_DOUBLE_EQ(s.U.lo(2), 0.0);
  ASSERT_EQ(s.X.count(), 1);
  EXPECT_DOUBLE_EQ(s.X.C(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(s.X.c(0), 4.0);
  EXPECT_DOUBLE_EQ(s.W.Q(1, 1), 0.09);
}

TEST(Quadrotor, JacobiansMatchFiniteDifferences) {
  Quadrotor m;
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec<10> x = randomState(rng);
    const Vec<3> w = randomState(rng).head<3>();
    Mat<10, 10> A;
    Mat<10, 3> B;
    Vec<10> fx;
    linearize(m, x, w, A, B, &fx);
    auto fOfX = [&](const Eigen::VectorXd& xx) {
      Vec<10> out;
      m.f<double>(Vec<10>(xx), w, out);
      return Eigen::VectorXd(out);
    };
    auto fOfW = [&](const Eigen::VectorXd& ww) {
      Vec<10> out;
      m.f<double>(x, Vec<3>(ww), out);
      return Eigen::VectorXd(out);
    };
    EXPECT_LT((A - fdJacobian(fOfX, x)).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((B - fdJacobian(fOfW, w)).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((fx - fOfX(x)).norm(), 1e-14);
    // The state-only Jacobian of the CE dynamics is bitwise the full one's state part.
    Mat<10, 10> Ax;
    Vec<10> fxx;
    jacobianX(m, x, w, Ax, fxx);
    EXPECT_EQ(Ax, A);
    EXPECT_EQ(fxx, fx);
  }
}

TEST(Quadrotor, HessiansMatchFiniteDifferencesOfJacobian) {
  Quadrotor m;
  std::mt19937_64 rng(8);
  for (int trial = 0; trial < 10; ++trial) {
    const Vec<10> x = randomState(rng);
    const Vec<3> w = randomState(rng).head<3>();
    std::array<Mat<13, 13>, 10> H;
    hessians(m, x, w, H);
    // Row i of [A B] as a function of z = (x, w); its Jacobian is H[i].
    for (int i = 0; i < 10; ++i) {
      auto grad = [&](const Eigen::VectorXd& z) {
        Mat<10, 10> A;
        Mat<10, 3> B;
        linearize(m, Vec<10>(z.head<10>()), Vec<3>(z.tail<3>()), A, B);
        Eigen::VectorXd g(13);
        g << A.row(i).transpose(), B.row(i).transpose();
        return g;
      };
      Eigen::VectorXd z(13);
      z << x, w;
      EXPECT_LT((H[i] - fdJacobian(grad, z)).cwiseAbs().maxCoeff(), 1e-6) << "component " << i;
      EXPECT_LT((H[i] - H[i].transpose()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(Quadrotor, InvalidParametersAreRejectedWithTheirName) {
  QuadrotorParams p;
  p.Qw(1) = -0.1;
  try {
    Quadrotor m(p);
    FAIL() << "negative disturbance variance accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("W.Q"), std::string::npos) << e.what();
  }
  p = {};
  p.kT = NAN;
  EXPECT_THROW(Quadrotor{p}, InvalidInput);
  p = {};
  p.tiltLimit = -1;  // makes lo > hi
  try {
    Quadrotor m(p);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("lo[0]"), std::string::npos) << e.what();
  }
}
