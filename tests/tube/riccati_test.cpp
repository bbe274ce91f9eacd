#include "tubempc/tube/riccati.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <random>
#include <string>

using namespace tubempc;
using Eigen::MatrixXd;

namespace {

MatrixXd randn(int r, int c, std::mt19937& gen) {
  std::normal_distribution<double> nd(0.0, 1.0);
  MatrixXd M(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) M(i, j) = nd(gen);
  return M;
}

// Independent residual check: ||A^T P + P A - P B R^-1 B^T P + Q||_F relative to its terms.
double careRelResidual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       const MatrixXd& P) {
  // P G P as (B^T P)^T R^-1 (B^T P): forming G first loses accuracy when ||P|| is large.
  const MatrixXd BtP = B.transpose() * P;
  const MatrixXd PA = P * A, PGP = BtP.transpose() * R.llt().solve(BtP);
  const MatrixXd Res = PA.transpose() + PA - PGP + Q;
  return Res.norm() / (Q.norm() + 2.0 * PA.norm() + PGP.norm());
}

MatrixXd closedLoop(const MatrixXd& A, const MatrixXd& B, const MatrixXd& R, const MatrixXd& P) {
  return A - B * R.llt().solve(B.transpose() * P);
}

double minEig(const MatrixXd& S) {
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(S, Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff();
}

// Everything a correct stabilising solution satisfies.
void expectStabilising(const CareResult& r, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                       const MatrixXd& R, double tol) {
  ASSERT_EQ(r.status, CareStatus::Ok) << to_string(r.status);
  ASSERT_EQ(r.P.rows(), A.rows());
  ASSERT_EQ(r.P.cols(), A.rows());
  EXPECT_LT(r.residual, tol);
  EXPECT_LT(careRelResidual(A, B, Q, R, r.P), tol);
  EXPECT_EQ((r.P - r.P.transpose()).norm(), 0.0);
  EXPECT_GE(minEig(r.P), -1e-10 * r.P.norm());
  EXPECT_TRUE(isHurwitz(closedLoop(A, B, R, r.P)));
  EXPECT_GT(r.iterations, 0);
}

// The 10-state quadrotor-like chain (linearised at hover).
void quadChain(MatrixXd& A, MatrixXd& B) {
  A = MatrixXd::Zero(10, 10);
  B = MatrixXd::Zero(10, 3);
  A(0, 3) = A(1, 4) = A(2, 5) = 1.0;
  A(3, 6) = A(4, 7) = 9.8;
  A(6, 6) = A(7, 7) = -8.0;
  A(6, 8) = A(7, 9) = 1.0;
  A(8, 6) = A(9, 7) = -10.0;
  B(5, 2) = 0.91;
  B(8, 0) = B(9, 1) = 10.0;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// CARE

TEST(Care, ScalarClosedForm) {
  // 2 a p - p^2 b^2 / r + q = 0  =>  p = r (a + sqrt(a^2 + b^2 q / r)) / b^2
  const double cases[][4] = {{1.0, 1.0, 1.0, 1.0},  {-2.0, 0.5, 3.0, 0.1}, {30.0, 2.0, 1e-3, 5.0},
                             {0.0, 1.0, 1.0, 1.0},  {-1.0, 1.0, 0.0, 1.0}, {2.0, 1.0, 0.0, 1.0},
                             {1e-3, 1e2, 1e2, 1e-2}};
  for (const auto& c : cases) {
    const double a = c[0], b = c[1], q = c[2], rr = c[3];
    MatrixXd A(1, 1), B(1, 1), Q(1, 1), R(1, 1);
    A << a;
    B << b;
    Q << q;
    R << rr;
    const double p = rr * (a + std::sqrt(a * a + b * b * q / rr)) / (b * b);
    const CareResult r = solveCare(A, B, Q, R);
    ASSERT_EQ(r.status, CareStatus::Ok) << "a=" << a;
    EXPECT_NEAR(r.P(0, 0), p, 1e-13 * std::max(1.0, std::abs(p))) << "a=" << a;
    EXPECT_LT(a - b * b / rr * r.P(0, 0), 0.0);
  }
}

TEST(Care, DoubleIntegratorAnalytic) {
  MatrixXd A(2, 2), B(2, 1), Q = MatrixXd::Identity(2, 2), R = MatrixXd::Identity(1, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const double s3 = std::sqrt(3.0);
  MatrixXd Pexact(2, 2);
  Pexact << s3, 1, 1, s3;
  const CareResult r = solveCare(A, B, Q, R);
  expectStabilising(r, A, B, Q, R, 1e-13);
  EXPECT_LT((r.P - Pexact).norm(), 1e-13);

  // Q = diag(1, 0), R = rho: p12 = sqrt(rho), p22 = sqrt(2) rho^(3/4), p11 = sqrt(2) rho^(1/4).
  const double rho = 0.01;
  MatrixXd Q2 = MatrixXd::Zero(2, 2);
  Q2(0, 0) = 1.0;
  MatrixXd R2 = rho * MatrixXd::Identity(1, 1);
  MatrixXd P2(2, 2);
  P2 << std::sqrt(2.0) * std::pow(rho, 0.25), std::sqrt(rho), std::sqrt(rho),
      std::sqrt(2.0) * std::pow(rho, 0.75);
  const CareResult r2 = solveCare(A, B, Q2, R2);
  expectStabilising(r2, A, B, Q2, R2, 1e-13);
  EXPECT_LT((r2.P - P2).norm(), 1e-12);
}

TEST(Care, ZeroQStableAIsZero) {
  MatrixXd A(2, 2), B(2, 1);
  A << -1, 2, 0, -3;
  B << 1, 1;
  const CareResult r = solveCare(A, B, MatrixXd::Zero(2, 2), MatrixXd::Identity(1, 1));
  ASSERT_EQ(r.status, CareStatus::Ok);
  EXPECT_LT(r.P.norm(), 1e-12);
}

TEST(Care, RandomStabilisableSystems) {
  std::mt19937 gen(12345);
  std::uniform_int_distribution<int> nDist(1, 12), mDist(1, 4);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = nDist(gen), m = mDist(gen);
    const MatrixXd A = randn(n, n, gen);
    const MatrixXd B = randn(n, m, gen);
    // Q = C^T C with C of random rank (often rank-deficient), R random SPD.
    const int p = std::uniform_int_distribution<int>(1, n)(gen);
    const MatrixXd C = randn(p, n, gen);
    const MatrixXd Q = C.transpose() * C;
    const MatrixXd L = randn(m, m, gen);
    const MatrixXd R = L * L.transpose() + 0.1 * MatrixXd::Identity(m, m);
    const CareResult r = solveCare(A, B, Q, R);
    SCOPED_TRACE("trial " + std::to_string(trial) + " n=" + std::to_string(n) +
                 " m=" + std::to_string(m));
    expectStabilising(r, A, B, Q, R, 1e-10);
  }
}

TEST(Care, StronglyUnstableShiftedRight) {
  // Eigenvalues shifted right by +20. With 2..4 inputs for up to 8 states ||P|| stays within
  // ~1e11 of ||Q||; see IllConditionedNeverGarbage for the single-input extreme.
  std::mt19937 gen(777);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 2 + trial % 7, m = 2 + trial % 3;
    const MatrixXd A = randn(n, n, gen) + 20.0 * MatrixXd::Identity(n, n);
    const MatrixXd B = randn(n, m, gen);
    const MatrixXd Q = MatrixXd::Identity(n, n);
    const MatrixXd R = MatrixXd::Identity(m, m);
    SCOPED_TRACE("trial " + std::to_string(trial));
    expectStabilising(solveCare(A, B, Q, R), A, B, Q, R, 1e-10);
  }
}

TEST(Care, IllConditionedNeverGarbage) {
  // Single-input, 12 states, all eigenvalues near +20: the true ||P|| reaches 1e15..1e23
  // (checked offline in 60-digit arithmetic), beyond double precision. Whatever the status,
  // an Ok answer must be a verified stabilising solution and a failure must carry no P.
  std::mt19937 gen(2024);
  int ok = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 2 + trial % 11, m = 1 + trial % 2;
    const MatrixXd A = randn(n, n, gen) + 20.0 * MatrixXd::Identity(n, n);
    const MatrixXd B = randn(n, m, gen);
    const MatrixXd Q = MatrixXd::Identity(n, n);
    const MatrixXd R = MatrixXd::Identity(m, m);
    SCOPED_TRACE("trial " + std::to_string(trial));
    const CareResult r = solveCare(A, B, Q, R);
    if (r.status == CareStatus::Ok) {
      ++ok;
      expectStabilising(r, A, B, Q, R, 1e-10);
    } else if (r.status == CareStatus::NotConverged) {
      ASSERT_EQ(r.P.rows(), n);
      EXPECT_TRUE(isHurwitz(closedLoop(A, B, R, r.P)));
      EXPECT_GT(r.residual, 1e-10);
    } else {
      EXPECT_EQ(r.status, CareStatus::NotStabilizable);
      EXPECT_EQ(r.P.size(), 0);
      EXPECT_TRUE(std::isinf(r.residual));
    }
  }
  EXPECT_GE(ok, 20);  // the small ones are fine
}

TEST(Care, QuadrotorChainShifted) {
  MatrixXd A, B;
  quadChain(A, B);
  const MatrixXd Q = MatrixXd::Identity(10, 10), R = MatrixXd::Identity(3, 3);
  for (double c : {0.0, 1.0, 5.0, 10.0, 20.0}) {
    SCOPED_TRACE("shift c = " + std::to_string(c));
    const MatrixXd Ah = A + c * MatrixXd::Identity(10, 10);
    const CareResult r = solveCare(Ah, B, Q, R);
    expectStabilising(r, Ah, B, Q, R, 1e-12);
    EXPECT_TRUE(isHurwitz(Ah - B * B.transpose() * r.P));
  }
}

TEST(Care, UncontrollableUnstableModeIsNotStabilizable) {
  // Mode 2 (eigenvalue +1) is not reached by B.
  MatrixXd A(3, 3), B(3, 1);
  A << -1, 1, 0,  //
      0, -2, 0,   //
      0, 0, 1;
  B << 0, 1, 0;
  const CareResult r = solveCare(A, B, MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1));
  EXPECT_EQ(r.status, CareStatus::NotStabilizable) << to_string(r.status);
  EXPECT_EQ(r.P.size(), 0);

  // Same with a rotated basis, so the uncontrollable mode is not axis-aligned.
  std::mt19937 gen(4);
  const MatrixXd T = randn(3, 3, gen) + 3.0 * MatrixXd::Identity(3, 3);
  const MatrixXd At = T * A * T.inverse(), Bt = T * B;
  const CareResult r2 = solveCare(At, Bt, MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1));
  EXPECT_EQ(r2.status, CareStatus::NotStabilizable) << to_string(r2.status);
}

TEST(Care, ImaginaryAxisHamiltonianIsNotStabilizable) {
  // Undamped uncontrollable oscillator: Hamiltonian eigenvalues +-i.
  MatrixXd A(2, 2), B = MatrixXd::Zero(2, 1);
  A << 0, 1, -1, 0;
  const CareResult r = solveCare(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_EQ(r.status, CareStatus::NotStabilizable) << to_string(r.status);

  // Integrator invisible in Q and uncontrollable: eigenvalue 0 of A and of H.
  MatrixXd A1(1, 1), B1 = MatrixXd::Zero(1, 1), Q1 = MatrixXd::Zero(1, 1);
  A1 << 0;
  EXPECT_EQ(solveCare(A1, B1, Q1, MatrixXd::Identity(1, 1)).status, CareStatus::NotStabilizable);
}

TEST(Care, LightlyDampedUncontrollableModes) {
  // An uncontrollable oscillator at -eps +- i is fine (P ~ 1 / (2 eps)); at +eps +- i there is
  // no stabilising solution, however small eps.
  for (double eps : {1e-3, 1e-6, 1e-9}) {
    SCOPED_TRACE("eps = " + std::to_string(eps));
    MatrixXd A(3, 3), B(3, 1);
    A << -eps, 1, 0,  //
        -1, -eps, 0,  //
        0, 0, 2;
    B << 0, 0, 1;
    const MatrixXd Q = MatrixXd::Identity(3, 3), R = MatrixXd::Identity(1, 1);
    const CareResult r = solveCare(A, B, Q, R);
    expectStabilising(r, A, B, Q, R, 1e-12);
    EXPECT_NEAR(r.P(0, 0), 1.0 / (2.0 * eps), 1e-9 / eps);
    A(0, 0) = A(1, 1) = eps;
    EXPECT_EQ(solveCare(A, B, Q, R).status, CareStatus::NotStabilizable);
  }
}

TEST(Care, InvalidInput) {
  MatrixXd A(2, 2), B(2, 1), Q = MatrixXd::Identity(2, 2), R = MatrixXd::Identity(1, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto status = [](const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r) {
    return solveCare(a, b, q, r).status;
  };
  MatrixXd X = A;
  X(0, 1) = nan;
  EXPECT_EQ(status(X, B, Q, R), CareStatus::InvalidInput);
  MatrixXd Bn = B;
  Bn(1, 0) = nan;
  EXPECT_EQ(status(A, Bn, Q, R), CareStatus::InvalidInput);
  MatrixXd Qn = Q;
  Qn(1, 1) = inf;
  EXPECT_EQ(status(A, B, Qn, R), CareStatus::InvalidInput);
  MatrixXd Rn = R;
  Rn(0, 0) = nan;
  EXPECT_EQ(status(A, B, Q, Rn), CareStatus::InvalidInput);
  // Sizes.
  EXPECT_EQ(status(MatrixXd::Zero(2, 3), B, Q, R), CareStatus::InvalidInput);
  EXPECT_EQ(status(A, MatrixXd::Zero(3, 1), Q, R), CareStatus::InvalidInput);
  EXPECT_EQ(status(A, B, MatrixXd::Identity(3, 3), R), CareStatus::InvalidInput);
  EXPECT_EQ(status(A, B, Q, MatrixXd::Identity(2, 2)), CareStatus::InvalidInput);
  EXPECT_EQ(status(MatrixXd(), MatrixXd(), MatrixXd(), MatrixXd()), CareStatus::InvalidInput);
  // R not PD, Q not symmetric, Q indefinite.
  EXPECT_EQ(status(A, B, Q, MatrixXd::Zero(1, 1)), CareStatus::InvalidInput);
  EXPECT_EQ(status(A, B, Q, -MatrixXd::Identity(1, 1)), CareStatus::InvalidInput);
  MatrixXd Qa = Q;
  Qa(0, 1) = 0.5;
  EXPECT_EQ(status(A, B, Qa, R), CareStatus::InvalidInput);
  MatrixXd Qi = Q;
  Qi(1, 1) = -1.0;
  EXPECT_EQ(status(A, B, Qi, R), CareStatus::InvalidInput);
  const CareResult r = solveCare(X, B, Q, R);
  EXPECT_EQ(r.P.size(), 0);
  EXPECT_STREQ(to_string(r.status), "invalid-input");
}

TEST(Care, ToString) {
  EXPECT_STREQ(to_string(CareStatus::Ok), "ok");
  EXPECT_STREQ(to_string(CareStatus::NotStabilizable), "not-stabilizable");
  EXPECT_STREQ(to_string(CareStatus::NotConverged), "not-converged");
}

// ---------------------------------------------------------------------------------------------
// Lyapunov and isHurwitz

TEST(Lyapunov, RandomResidualAndKroneckerReference) {
  std::mt19937 gen(99);
  for (int trial = 0; trial < 100; ++trial) {
    const int n = 1 + trial % 15;
    MatrixXd A = randn(n, n, gen);
    // Make it Hurwitz by shifting past the spectral abscissa.
    Eigen::EigenSolver<MatrixXd> es(A, false);
    A -= (es.eigenvalues().real().maxCoeff() + 0.5) * MatrixXd::Identity(n, n);
    const MatrixXd C = randn(n, n, gen);
    const MatrixXd Q = C.transpose() * C;
    MatrixXd X;
    ASSERT_TRUE(solveLyapunov(A, Q, X));
    const MatrixXd Res = A.transpose() * X + X * A + Q;
    EXPECT_LT(Res.norm() / (Q.norm() + 2.0 * (X * A).norm()), 1e-14) << "trial " << trial;
    EXPECT_EQ((X - X.transpose()).norm(), 0.0);
    EXPECT_GE(minEig(X), -1e-12 * X.norm());
    if (n <= 8) {  // Kronecker reference: (I (x) A^T + A^T (x) I) vec X = -vec Q
      const MatrixXd I = MatrixXd::Identity(n, n);
      MatrixXd K = MatrixXd::Zero(n * n, n * n);
      for (int j = 0; j < n; ++j) {
        K.block(j * n, j * n, n, n) += A.transpose();
        for (int i = 0; i < n; ++i) K.block(j * n, i * n, n, n) += A(i, j) * I;
      }
      const Eigen::VectorXd x =
          K.fullPivLu().solve(-Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n));
      EXPECT_LT((Eigen::Map<const Eigen::VectorXd>(X.data(), n * n) - x).norm(),
                1e-10 * std::max(1.0, x.norm()));
    }
  }
}

TEST(Lyapunov, NonSymmetricQAndUnstableA) {
  // The solution is unique whenever lambda_i + lambda_j != 0, also for non-Hurwitz A.
  std::mt19937 gen(5);
  const int n = 7;
  const MatrixXd A = randn(n, n, gen) + 0.3 * MatrixXd::Identity(n, n);
  const MatrixXd Q = randn(n, n, gen);
  MatrixXd X;
  ASSERT_TRUE(solveLyapunov(A, Q, X));
  const MatrixXd Res = A.transpose() * X + X * A + Q;
  EXPECT_LT(Res.norm() / (Q.norm() + 2.0 * (X * A).norm()), 1e-13);
}

TEST(Lyapunov, ComplexPairsAndNonNormal) {
  // Lightly damped oscillators plus a strongly non-normal coupling.
  MatrixXd A = MatrixXd::Zero(6, 6);
  A << -0.01, 5, 100, 0, 0, 0,  //
      -5, -0.01, 0, 100, 0, 0,  //
      0, 0, -0.2, 1, 50, 0,     //
      0, 0, -1, -0.2, 0, 50,    //
      0, 0, 0, 0, -3, 0,        //
      0, 0, 0, 0, 0, -4;
  const MatrixXd Q = MatrixXd::Identity(6, 6);
  MatrixXd X;
  ASSERT_TRUE(solveLyapunov(A, Q, X));
  const MatrixXd Res = A.transpose() * X + X * A + Q;
  EXPECT_LT(Res.norm() / (Q.norm() + 2.0 * (X * A).norm()), 1e-14);
  EXPECT_GT(minEig(X), 0.0);
}

TEST(Lyapunov, SingularAndInvalid) {
  MatrixXd A(2, 2), X = MatrixXd::Constant(1, 1, 42.0);
  A << 0, 1, -1, 0;  // eigenvalues +-i: lambda_1 + lambda_2 = 0
  EXPECT_FALSE(solveLyapunov(A, MatrixXd::Identity(2, 2), X));
  MatrixXd D(2, 2);
  D << 1, 0, 0, -1;  // 1 + (-1) = 0
  EXPECT_FALSE(solveLyapunov(D, MatrixXd::Identity(2, 2), X));
  EXPECT_FALSE(solveLyapunov(MatrixXd::Zero(3, 3), MatrixXd::Identity(3, 3), X));
  EXPECT_FALSE(solveLyapunov(MatrixXd::Identity(2, 3), MatrixXd::Identity(2, 2), X));
  EXPECT_FALSE(solveLyapunov(-MatrixXd::Identity(2, 2), MatrixXd::Identity(3, 3), X));
  MatrixXd An = -MatrixXd::Identity(2, 2);
  An(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(solveLyapunov(An, MatrixXd::Identity(2, 2), X));
  EXPECT_FALSE(solveLyapunov(MatrixXd(), MatrixXd(), X));
  EXPECT_EQ(X.size(), 1);  // untouched on failure
  EXPECT_EQ(X(0, 0), 42.0);
}

TEST(Lyapunov, ScalarClosedForm) {
  MatrixXd A(1, 1), Q(1, 1), X;
  A << -2.5;
  Q << 3.0;
  ASSERT_TRUE(solveLyapunov(A, Q, X));
  EXPECT_NEAR(X(0, 0), 3.0 / 5.0, 1e-15);
}

TEST(IsHurwitz, Basics) {
  MatrixXd A(2, 2);
  A << -1, 100, 0, -2;
  EXPECT_TRUE(isHurwitz(A));
  EXPECT_TRUE(isHurwitz(A, 0.5));
  EXPECT_FALSE(isHurwitz(A, 1.0));
  A << 0, 1, -1, 0;
  EXPECT_FALSE(isHurwitz(A));
  EXPECT_FALSE(isHurwitz(MatrixXd::Identity(2, 3)));
  MatrixXd N = -MatrixXd::Identity(2, 2);
  N(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(isHurwitz(N));
  EXPECT_TRUE(isHurwitz(MatrixXd()));
}
