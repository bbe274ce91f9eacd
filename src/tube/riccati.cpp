// CARE via the matrix sign function of the Hamiltonian + Newton-Kleinman defect correction;
// Lyapunov via Bartels-Stewart on the real Schur form. See docs/riccati.md.
//
// Why the sign function. The textbook Schur method needs an *ordered* real Schur form of the
// 2n x 2n Hamiltonian (stable eigenvalues first), and Eigen 3.4 has no eigenvalue reordering.
// The sign function needs only LU factorisations and inverses, it is backward-stable enough to
// give a P whose closed loop is Hurwitz, and it fails loudly (no convergence, singular
// iterate) exactly when the Hamiltonian has eigenvalues on the imaginary axis, i.e. when no
// stabilising solution exists. Its accuracy is limited (roughly eps * cond of the stable
// invariant subspace), so the result is then polished by Newton-Kleinman steps in defect-
// correction form (each step one Lyapunov solve), which converge quadratically from a
// stabilising initial guess and drive the relative residual to round-off level.
//
// Why Bartels-Stewart for the Lyapunov steps. It is O(n^3) for any n (the Kronecker form is
// O(n^6) and its LU on n^2 unknowns is no more accurate), it reuses one Schur decomposition for
// the iterative-refinement step, and its 1x1/2x2 block solves expose the singular case
// (lambda_i + lambda_j = 0) directly.
#include "tubempc/tube/riccati.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <new>
#include <vector>

namespace tubempc {

namespace {

using Eigen::MatrixXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

constexpr double kSymTol = 1e-10;  // relative asymmetry accepted in Q and R
constexpr double kPsdTol = 1e-10;  // lambda_min(Q) >= -kPsdTol * ||Q||_2
constexpr int kMaxSignIterations = 100;
constexpr int kMaxNewtonSteps = 50;
constexpr int kMaxScalingPasses = 3;
constexpr double kAcceptResidual = 1e-10;  // Ok threshold on the relative residual

// ---------------------------------------------------------------------------------------------
// Lyapunov: A^T X + X A + Q = 0 with A = U T U^T (real Schur), so T^T Y + Y T + U^T Q U = 0
// for Y = U^T X U, solved block by block (blocks = 1x1 real or 2x2 complex-pair Schur blocks).

struct SchurLyapunov {
  MatrixXd T, U;
  std::vector<int> start, size;  // diagonal blocks of T
};

bool prepareSchur(const MatrixXd& A, SchurLyapunov& s) {
  const int n = static_cast<int>(A.rows());
  Eigen::RealSchur<MatrixXd> schur(A, /*computeU=*/true);
  if (schur.info() != Eigen::Success) return false;
  s.T = schur.matrixT();
  s.U = schur.matrixU();
  if (!s.T.allFinite() || !s.U.allFinite()) return false;
  // Eigen's RealSchur writes exact zeros on the subdiagonal where it deflates.
  s.start.clear();
  s.size.clear();
  for (int i = 0; i < n;) {
    const int p = (i + 1 < n && s.T(i + 1, i) != 0.0) ? 2 : 1;
    if (p == 2 && i + 2 < n && s.T(i + 2, i + 1) != 0.0) return false;  // not quasi-triangular
    s.start.push_back(i);
    s.size.push_back(p);
    i += p;
  }
  // The Lyapunov operator has eigenvalues lambda_i + lambda_j; reject a (numerically) singular
  // one. The eigenvalues are read off the diagonal blocks.
  std::vector<std::complex<double>> lam;
  lam.reserve(n);
  for (std::size_t b = 0; b < s.start.size(); ++b) {
    const int i = s.start[b];
    if (s.size[b] == 1) {
      lam.emplace_back(s.T(i, i), 0.0);
    } else {
      const double a = s.T(i, i), bb = s.T(i, i + 1), c = s.T(i + 1, i), d = s.T(i + 1, i + 1);
      const double mean = 0.5 * (a + d), disc = 0.25 * (a - d) * (a - d) + bb * c;
      const std::complex<double> root = std::sqrt(std::complex<double>(disc, 0.0));
      lam.push_back(mean + root);
      lam.push_back(mean - root);
    }
  }
  const double scale = std::max(s.T.norm(), std::numeric_limits<double>::min());
  const double tol = 10.0 * n * kEps * scale;
  for (std::size_t i = 0; i < lam.size(); ++i)
    for (std::size_t j = i; j < lam.size(); ++j)
      if (std::abs(lam[i] + lam[j]) <= tol) return false;
  return true;
}

// Solves T^T Y + Y T = -C for Y (T quasi-upper-triangular, blocks from s).
bool solveSchurLyapunov(const SchurLyapunov& s, const MatrixXd& C, MatrixXd& Y) {
  const int n = static_cast<int>(s.T.rows());
  const MatrixXd& T = s.T;
  Y.setZero(n, n);
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
  using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4, 1>;
  MatrixXd rhs;
  for (std::size_t bj = 0; bj < s.start.size(); ++bj) {
    const int j0 = s.start[bj], q = s.size[bj];
    for (std::size_t bi = 0; bi < s.start.size(); ++bi) {
      const int i0 = s.start[bi], p = s.size[bi];
      // T_II^T Y_IJ + Y_IJ T_JJ = -C_IJ - sum_{K<I} T_KI^T Y_KJ - sum_{K<J} Y_IK T_KJ
      rhs = -C.block(i0, j0, p, q);
      if (i0 > 0) rhs.noalias() -= T.block(0, i0, i0, p).transpose() * Y.block(0, j0, i0, q);
      if (j0 > 0) rhs.noalias() -= Y.block(i0, 0, p, j0) * T.block(0, j0, j0, q);
      // Kronecker form of the <= 4 x 4 system: (I_q (x) T_II^T + T_JJ^T (x) I_p) vec(Y_IJ).
      const int k = p * q;
      Small M = Small::Zero(k, k);
      for (int c = 0; c < q; ++c)
        for (int a = 0; a < p; ++a)
          for (int b = 0; b < p; ++b) M(c * p + a, c * p + b) += T(i0 + b, i0 + a);
      for (int c = 0; c < q; ++c)
        for (int d = 0; d < q; ++d)
          for (int a = 0; a < p; ++a) M(c * p + a, d * p + a) += T(j0 + d, j0 + c);
      SmallVec v(k);
      for (int c = 0; c < q; ++c)
        for (int a = 0; a < p; ++a) v(c * p + a) = rhs(a, c);
      Eigen::FullPivLU<Small> lu(M);
      if (!lu.isInvertible()) return false;
      const SmallVec y = lu.solve(v);
      for (int c = 0; c < q; ++c)
        for (int a = 0; a < p; ++a) Y(i0 + a, j0 + c) = y(c * p + a);
    }
  }
  return Y.allFinite();
}

bool lyapunovImpl(const MatrixXd& A, const MatrixXd& Q, MatrixXd& X) {
  const Eigen::Index n = A.rows();
  if (n == 0 || A.cols() != n || Q.rows() != n || Q.cols() != n) return false;
  if (!A.allFinite() || !Q.allFinite()) return false;
  SchurLyapunov s;
  if (!prepareSchur(A, s)) return false;
  const double qNorm = Q.norm();
  const bool symmetric = (Q - Q.transpose()).norm() <= kSymTol * qNorm;
  MatrixXd Y, Xk;
  MatrixXd C = s.U.transpose() * Q * s.U;
  if (!solveSchurLyapunov(s, C, Y)) return false;
  Xk.noalias() = s.U * Y * s.U.transpose();
  if (symmetric) Xk = (0.5 * (Xk + Xk.transpose())).eval();
  // Iterative refinement: a step or two on the residual fixes the round-off amplified by a
  // non-normal A or an ill-conditioned U.
  auto residualOf = [&](const MatrixXd& Xc) {
    MatrixXd Rs;
    if (symmetric) {
      const MatrixXd F = Xc * A;
      Rs = F.transpose() + F + 0.5 * (Q + Q.transpose());
    } else {
      Rs = A.transpose() * Xc + Xc * A + Q;
    }
    return Rs;
  };
  MatrixXd Res = residualOf(Xk);
  double resNorm = Res.norm();
  for (int it = 0; it < 3 && resNorm > 0.0; ++it) {
    const double scale = qNorm + 2.0 * (Xk * A).norm();
    if (resNorm <= 4.0 * kEps * scale) break;
    C.noalias() = s.U.transpose() * Res * s.U;
    if (!solveSchurLyapunov(s, C, Y)) break;
    MatrixXd Xn = Xk + s.U * Y * s.U.transpose();
    if (symmetric) Xn = (0.5 * (Xn + Xn.transpose())).eval();
    MatrixXd Rn = residualOf(Xn);
    const double rn = Rn.norm();
    if (!(rn < resNorm)) break;
    Xk.swap(Xn);
    Res.swap(Rn);
    resNorm = rn;
  }
  if (!Xk.allFinite()) return false;
  X = std::move(Xk);
  return true;
}

// ---------------------------------------------------------------------------------------------
// CARE helpers.

bool isSymmetric(const MatrixXd& M) { return (M - M.transpose()).norm() <= kSymTol * M.norm(); }

struct CareData {
  MatrixXd A, B, Q;
  Eigen::LLT<MatrixXd> Rllt;
  MatrixXd W;  // L^-1 B^T with R = L L^T, so G = B R^-1 B^T = W^T W
  MatrixXd G;
};

// Relative residual of P; also returns the (symmetrised) residual matrix.
double careResidual(const CareData& d, const MatrixXd& P, MatrixXd& Res) {
  const MatrixXd PA = P * d.A;
  const MatrixXd WP = d.W * P;
  MatrixXd PGP = WP.transpose() * WP;
  Res = PA.transpose() + PA - PGP + d.Q;
  Res = (0.5 * (Res + Res.transpose())).eval();
  const double denom = d.Q.norm() + 2.0 * PA.norm() + PGP.norm();
  const double r = Res.norm();
  if (!std::isfinite(r) || !std::isfinite(denom)) return kInf;
  return denom > 0.0 ? r / denom : r;
}

// Makes a Hamiltonian-structured iterate exactly Hamiltonian: J Z symmetric with
// J = [0 I; -I 0], i.e. Z12 = Z12^T, Z21 = Z21^T, Z22 = -Z11^T.
void enforceHamiltonian(MatrixXd& Z, Eigen::Index n) {
  MatrixXd Z11 = 0.5 * (Z.topLeftCorner(n, n) - Z.bottomRightCorner(n, n).transpose());
  MatrixXd Z12 = 0.5 * (Z.topRightCorner(n, n) + Z.topRightCorner(n, n).transpose());
  MatrixXd Z21 = 0.5 * (Z.bottomLeftCorner(n, n) + Z.bottomLeftCorner(n, n).transpose());
  Z.topLeftCorner(n, n) = Z11;
  Z.bottomRightCorner(n, n) = -Z11.transpose();
  Z.topRightCorner(n, n) = Z12;
  Z.bottomLeftCorner(n, n) = Z21;
}

// Newton iteration for sign(H) with determinant scaling, Z <- (Z / c + c Z^-1) / 2,
// c = |det Z|^(1/2n). Returns false if an iterate is singular or non-finite or the iteration
// does not converge: all symptoms of eigenvalues on (or numerically on) the imaginary axis.
bool hamiltonianSign(MatrixXd& Z, Eigen::Index n, int& iterations) {
  const Eigen::Index n2 = 2 * n;
  bool scaling = true, finishing = false;
  double prevChange = kInf;
  for (iterations = 0; iterations < kMaxSignIterations;) {
    Eigen::PartialPivLU<MatrixXd> lu(Z);
    const auto& LU = lu.matrixLU();
    double logDet = 0.0;
    for (Eigen::Index i = 0; i < n2; ++i) {
      const double u = std::abs(LU(i, i));
      if (!(u > 0.0) || !std::isfinite(u)) return false;
      logDet += std::log(u);
    }
    double c = 1.0;
    if (scaling) {
      c = std::exp(logDet / static_cast<double>(n2));
      if (!(c > 0.0) || !std::isfinite(c)) c = 1.0;
    }
    MatrixXd Zn = (0.5 / c) * Z;
    Zn.noalias() += (0.5 * c) * lu.inverse();
    enforceHamiltonian(Zn, n);
    ++iterations;
    if (!Zn.allFinite()) return false;
    const double change = (Zn - Z).lpNorm<1>() / std::max(Zn.lpNorm<1>(), 1e-300);
    Z.swap(Zn);
    if (finishing) return true;
    // Determinant scaling speeds up the early phase but spoils quadratic convergence at the end.
    if (change < 1e-2) scaling = false;
    // Quadratic convergence: once the change is ~1e-9, one more step reaches round-off.
    // Stagnation near round-off (change no longer shrinking) also means converged.
    if (change < 1e-9 || change <= 100.0 * n2 * kEps) finishing = true;
    if (!scaling && change < 1e-6 && change >= prevChange) finishing = true;
    prevChange = scaling ? kInf : change;
  }
  return false;
}

CareResult fail(CareStatus s, int iterations = 0) {
  CareResult r;
  r.status = s;
  r.P.resize(0, 0);
  r.residual = kInf;
  r.iterations = iterations;
  return r;
}

// Sign-function solution of the CARE with the Hamiltonian scaled by alpha (P = alpha * Pt,
// A^T Pt + Pt A - Pt (alpha G) Pt + Q / alpha = 0). False if the sign iteration fails.
bool signSolution(const CareData& d, double alpha, MatrixXd& P, int& iterations) {
  const Eigen::Index n = d.A.rows();
  MatrixXd Z(2 * n, 2 * n);
  Z.topLeftCorner(n, n) = d.A;
  Z.topRightCorner(n, n) = -alpha * d.G;
  Z.bottomLeftCorner(n, n) = -d.Q / alpha;
  Z.bottomRightCorner(n, n) = -d.A.transpose();
  if (!hamiltonianSign(Z, n, iterations)) return false;
  // The stable invariant subspace span[I; Pt] is the null space of S + I:
  //   [S12; S22 + I] Pt = -[S11 + I; S21]   (2n x n, consistent in exact arithmetic).
  // A rank-deficient left side (the stable subspace is not a graph, e.g. an uncontrollable
  // unstable mode) gives a P that fails the closed-loop test later, so no rank decision here.
  MatrixXd M(2 * n, n), rhs(2 * n, n);
  M.topRows(n) = Z.topRightCorner(n, n);
  M.bottomRows(n) = Z.bottomRightCorner(n, n) + MatrixXd::Identity(n, n);
  rhs.topRows(n) = -(Z.topLeftCorner(n, n) + MatrixXd::Identity(n, n));
  rhs.bottomRows(n) = -Z.bottomLeftCorner(n, n);
  P = alpha * Eigen::ColPivHouseholderQR<MatrixXd>(M).solve(rhs);
  P = (0.5 * (P + P.transpose())).eval();
  return P.allFinite();
}

// Newton-Kleinman refinement in defect-correction form: with A_k = A - G P_k, the correction
// D solves A_k^T D + D A_k + Res(P_k) = 0, and Res(P_k + D) = -D G D (quadratic convergence,
// one Lyapunov solve per step). Updates best/bestRel with the stabilising iterate of smallest
// residual; returns the number of steps taken.
int refineNewton(const CareData& d, MatrixXd P, MatrixXd& best, double& bestRel) {
  const double n = static_cast<double>(d.A.rows());
  MatrixXd Res, D;
  double prevRel = kInf;
  int steps = 0;
  for (int k = 0; k <= kMaxNewtonSteps; ++k) {
    const double rel = careResidual(d, P, Res);
    if (!std::isfinite(rel)) break;
    const MatrixXd Acl = d.A - d.G * P;
    if (!isHurwitz(Acl)) break;  // Newton-Kleinman needs a stabilising iterate
    if (rel < bestRel) {
      best = P;
      bestRel = rel;
    }
    if (rel <= n * kEps) break;
    if (rel < 1e-11 && rel > 0.5 * prevRel) break;  // stagnation at round-off level
    if (k == kMaxNewtonSteps) break;
    prevRel = rel;
    if (!lyapunovImpl(Acl, Res, D)) break;
    ++steps;
    P += D;
    P = (0.5 * (P + P.transpose())).eval();
    if (!P.allFinite()) break;
  }
  return steps;
}

CareResult careImpl(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R) {
  // --- Validation ----------------------------------------------------------------------------
  const Eigen::Index n = A.rows(), m = B.cols();
  if (n == 0 || m == 0 || A.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n ||
      R.rows() != m || R.cols() != m)
    return fail(CareStatus::InvalidInput);
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite())
    return fail(CareStatus::InvalidInput);
  if (!isSymmetric(Q) || !isSymmetric(R)) return fail(CareStatus::InvalidInput);

  CareData d;
  d.A = A;
  d.B = B;
  d.Q = 0.5 * (Q + Q.transpose());
  const MatrixXd Rs = 0.5 * (R + R.transpose());
  {
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(d.Q, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return fail(CareStatus::InvalidInput);
    const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
    if (es.eigenvalues().minCoeff() < -kPsdTol * lmax) return fail(CareStatus::InvalidInput);
  }
  {
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(Rs, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return fail(CareStatus::InvalidInput);
    const double lmin = es.eigenvalues().minCoeff(), lmax = es.eigenvalues().maxCoeff();
    if (!(lmin > 0.0) || lmin <= static_cast<double>(m) * kEps * lmax)
      return fail(CareStatus::InvalidInput);
  }
  d.Rllt.compute(Rs);
  if (d.Rllt.info() != Eigen::Success) return fail(CareStatus::InvalidInput);
  d.W = d.Rllt.matrixL().solve(B.transpose());
  d.G = d.W.transpose() * d.W;
  if (!d.W.allFinite() || !d.G.allFinite()) return fail(CareStatus::InvalidInput);

  // --- Sign function, then Newton-Kleinman; rescaled retries for badly scaled P ------------
  // The first pass balances the off-diagonal blocks of the Hamiltonian. When the solution is
  // far larger (or smaller) than that guess, the graph basis [I; P / alpha] of the stable
  // subspace is ill-conditioned and the extracted P may not even be stabilising; a second pass
  // with alpha = ||P|| makes the basis well conditioned.
  const double qn = d.Q.norm(), gn = d.G.norm();
  double alpha = 1.0;
  if (qn > 0.0 && gn > 0.0) alpha = std::sqrt(qn / gn);
  MatrixXd best;
  double bestRel = kInf;
  int iterations = 0;
  for (int pass = 0; pass < kMaxScalingPasses; ++pass) {
    MatrixXd P;
    int signIterations = 0;
    const bool haveP = signSolution(d, alpha, P, signIterations);
    iterations += signIterations;
    if (!haveP) break;  // singular / non-convergent sign iteration: imaginary-axis eigenvalues
    iterations += refineNewton(d, P, best, bestRel);
    if (bestRel <= kAcceptResidual) break;
    const double pn = P.norm();
    if (!(pn > 0.0) || !std::isfinite(pn)) break;
    const double ratio = pn / alpha;
    if (ratio < 1e2 && ratio > 1e-2) break;  // the scaling was already adequate
    alpha = pn;
  }
  // No stabilising iterate: the closed loop is not Hurwitz, there is no stabilising solution.
  if (!std::isfinite(bestRel)) return fail(CareStatus::NotStabilizable, iterations);

  CareResult out;
  out.P = std::move(best);
  out.residual = bestRel;
  out.iterations = iterations;
  out.status = bestRel <= kAcceptResidual ? CareStatus::Ok : CareStatus::NotConverged;
  // A stabilising solution with Q PSD is PSD; a clearly indefinite P means a numerical failure.
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(out.P, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) {
    out.status = CareStatus::NotConverged;
  } else {
    const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
    if (es.eigenvalues().minCoeff() < -std::sqrt(kEps) * lmax)
      out.status = CareStatus::NotConverged;
  }
  return out;
}

}  // namespace

const char* to_string(CareStatus s) {
  switch (s) {
    case CareStatus::Ok:
      return "ok";
    case CareStatus::NotStabilizable:
      return "not-stabilizable";
    case CareStatus::InvalidInput:
      return "invalid-input";
    case CareStatus::NotConverged:
      return "not-converged";
  }
  return "unknown";
}

bool isHurwitz(const Eigen::MatrixXd& A, double margin) {
  if (A.rows() != A.cols() || !A.allFinite() || !std::isfinite(margin)) return false;
  if (A.rows() == 0) return true;
  try {
    Eigen::EigenSolver<MatrixXd> es(A, /*computeEigenvectors=*/false);
    if (es.info() != Eigen::Success) return false;
    return (es.eigenvalues().real().array() < -margin).all();
  } catch (...) {
    return false;
  }
}

bool solveLyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q, Eigen::MatrixXd& X) {
  try {
    return lyapunovImpl(A, Q, X);
  } catch (...) {  // std::bad_alloc: report failure, never throw
    return false;
  }
}

CareResult solveCare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                     const Eigen::MatrixXd& R) {
  try {
    return careImpl(A, B, Q, R);
  } catch (...) {  // std::bad_alloc: report failure, never throw
    return fail(CareStatus::NotConverged);
  }
}

}  // namespace tubempc
