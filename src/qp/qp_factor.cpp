// Factorisation and working-set updates of DenseQpSolver (Goldfarb-Idnani 1983).
//
// Invariants, with N the q active normals (columns, signed so that n^T x >= b):
//   H = L L^T (L lower triangular),  J = L^-T Q (Q orthogonal),  J^T N = [R; 0],
// R q x q upper triangular. Then H^-1 = J J^T, J1 = J(:, 0:q) spans the active normals in the
// H^-1 metric and J2 = J(:, q:n) spans their null space. Constraints enter and leave by plane
// rotations applied to the columns of J (and rows of R), O(n (n - q)) per change.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "tubempc/qp/qp_solver.hpp"

namespace tubempc {
namespace {

// Columns (a, b) <- (c a + s b, c b - s a): the rotation that maps (a0, b0) to (h, 0).
inline void rotateColumns(double* __restrict a, double* __restrict b, int len, double c, double s) {
  for (int i = 0; i < len; ++i) {
    const double ai = a[i], bi = b[i];
    a[i] = c * ai + s * bi;
    b[i] = c * bi - s * ai;
  }
}

// y += a x over len entries.
inline void axpy(double* __restrict y, const double* __restrict x, double a, int len) {
  for (int i = 0; i < len; ++i) y[i] += a * x[i];
}

// c, s of the rotation zeroing b against a; returns h = |(a, b)|. The operands are entries
// of J^T n or R, far from overflow, so the plain formula beats std::hypot.
inline double givens(double a, double b, double& c, double& s) {
  const double h = std::sqrt(a * a + b * b);
  c = a / h;
  s = b / h;
  return h;
}

}  // namespace

bool DenseQpSolver::sameHessian(const MatXX& H) const {
  // Bitwise, upper triangle (all the solver reads): O(n^2) against the O(n^3) it saves.
  for (int j = 0; j < n_; ++j)
    if (std::memcmp(H.col(j).data(), Hlast_.col(j).data(), sizeof(double) * (j + 1)) != 0)
      return false;
  return true;
}

void DenseQpSolver::findCoupled(const MatXX& H) {
  // Index i is coupled if row i of H (upper triangle and, by symmetry, column i above the
  // diagonal) has a nonzero off-diagonal entry. Sums of |H_ij| find that exactly (a sum of
  // non-negative terms is zero only if all are; NaN counts as nonzero) and vectorise.
  auto rowSum = tmp_.head(n_);
  rowSum.setZero();
  for (int j = 0; j < n_; ++j) {
    const auto above = H.col(j).head(j).cwiseAbs();
    rowSum.head(j) += above;
    coupled_[j] = opt_.exploitStructure ? above.sum() != 0.0 : 1;
  }
  nb_ = 0;
  for (int i = 0; i < n_; ++i) {
    coupled_[i] |= rowSum(i) != 0.0;
    if (coupled_[i]) blk_[nb_++] = i;
  }
}

bool DenseQpSolver::factorBlock(const MatXX& H, double pivotMin) {
  const int nb = nb_;
  // The block's upper triangle goes into L_'s upper triangle; L overwrites the lower one.
  for (int jj = 0; jj < nb; ++jj)
    for (int ii = 0; ii <= jj; ++ii) L_(ii, jj) = H(blk_[ii], blk_[jj]);
  // Block = L L^T, left-looking: column j takes one axpy per earlier column (row j of the
  // upper triangle is column j by symmetry). Plain loops beat Eigen's gemv at the block sizes
  // of the RTI (9-18, call overhead) and stay within 10 % of it at 105; no blocking buffers.
  for (int j = 0; j < nb; ++j) {
    double* lj = L_.col(j).data();
    for (int i = j; i < nb; ++i) lj[i] = L_(j, i);
    for (int k = 0; k < j; ++k)
      if (const double a = L_(j, k); a != 0.0) axpy(lj + j, L_.col(k).data() + j, -a, nb - j);
    if (!(lj[j] > pivotMin)) return false;
    const double d = std::sqrt(lj[j]);
    lj[j] = d;
    for (int i = j + 1; i < nb; ++i) lj[i] /= d;
  }
  // Its L^-T, bordered by columns: with U = L^T = [U11 u; 0 d],
  // U^-1 = [U11^-1, -U11^-1 u / d; 0, 1 / d]; U11^-1 is upper triangular, so column k of it
  // contributes to rows 0..k only.
  for (int j = 0; j < nb; ++j) {
    double* jcol = Jb_.col(j).data();
    for (int i = 0; i < nb; ++i) jcol[i] = 0.0;
    const double dinv = 1.0 / L_(j, j);
    for (int k = 0; k < j; ++k)
      if (const double a = L_(j, k); a != 0.0) axpy(jcol, Jb_.col(k).data(), a, k + 1);
    for (int i = 0; i < j; ++i) jcol[i] *= -dinv;
    jcol[j] = dinv;
  }
  return true;
}

void DenseQpSolver::resetJ() {
  // J = L^-T with Q = I: Jb_ on the coupled block, jd_ on the diagonal, zero elsewhere.
  if (nb_ == n_) {
    J_ = Jb_;
    return;
  }
  for (int j = 0; j < n_; ++j) {
    J_.col(j).setZero();  // column by column: J_ is dense after the rotations of a solve
    if (!coupled_[j]) J_(j, j) = jd_(j);
  }
  for (int jj = 0; jj < nb_; ++jj)
    for (int ii = 0; ii <= jj; ++ii) J_(blk_[ii], blk_[jj]) = Jb_(ii, jj);
}

bool DenseQpSolver::factorize(const MatXX& H) {
  q_ = 0;
  // The relaxed re-solve of the RTI (and any QP on the same H) skips the factorisation.
  if (factorValid_ && factorPdTol_ == opt_.pdTol && factorStructure_ == opt_.exploitStructure &&
      sameHessian(H)) {
    resetJ();
    return true;
  }
  factorValid_ = false;
  const int n = n_;
  double maxDiag = 0;
  for (int j = 0; j < n; ++j) maxDiag = std::max(maxDiag, H(j, j));
  if (!(maxDiag > 0)) return false;
  const double pivotMin = opt_.pdTol * maxDiag;
  // With P the permutation that puts the coupled indices first, P H P^T = diag(H_BB, D), so
  // L and L^-T are block diagonal too: a dense factor of H_BB and square roots of D. Working
  // on the index set keeps J in the original order; a dense H is the plain dense path
  // (docs/qp.md, "Structure of H").
  findCoupled(H);
  for (int i = 0; i < n; ++i) {
    if (coupled_[i]) continue;
    if (!(H(i, i) > pivotMin)) return false;
    jd_(i) = 1.0 / std::sqrt(H(i, i));
  }
  if (!factorBlock(H, pivotMin)) return false;
  for (int j = 0; j < n; ++j) Hlast_.col(j).head(j + 1) = H.col(j).head(j + 1);
  factorValid_ = true;
  factorPdTol_ = opt_.pdTol;
  factorStructure_ = opt_.exploitStructure;
  resetJ();
  return true;
}

void DenseQpSolver::computeD(int k, int sign) {
  // Bounds: J^T e_k is row k of J, O(n) instead of O(n^2).
  if (k < n_) {
    if (sign > 0)
      d_ = J_.row(k).transpose();
    else
      d_ = -J_.row(k).transpose();
  } else {
    d_.noalias() = J_.transpose() * np_;
  }
}

bool DenseQpSolver::dependent() const {
  if (q_ >= n_) return true;
  return d_.tail(n_ - q_).norm() <= opt_.dependenceTol * d_.norm();
}

void DenseQpSolver::addActive(int k, int sign, bool equality, double u, double b) {
  const int n = n_, q = q_;
  // Rotate d(q+1:n) into d(q), bottom up; J's columns follow so that J^T n stays d. Each
  // nonzero d(i) is rotated into the next nonzero above it (or into d(q)): for a dense d
  // that is the adjacent pair, for a sparse one (a bound normal against a triangular or
  // block-diagonal J) it skips the zeros, O(n) per nonzero instead of per position.
  int i = n - 1;
  while (i > q) {
    if (d_(i) == 0.0) {
      --i;
      continue;
    }
    int j = i - 1;
    while (j > q && d_(j) == 0.0) --j;
    double c, s;
    d_(j) = givens(d_(j), d_(i), c, s);
    d_(i) = 0.0;
    rotateColumns(J_.col(j).data(), J_.col(i).data(), n, c, s);
    i = j;
  }
  R_.col(q).head(q + 1) = d_.head(q + 1);
  actIdx_[q] = k;
  actSign_[q] = static_cast<std::int8_t>(sign);
  actEq_[q] = equality ? 1 : 0;
  u_(q) = u;
  bAct_(q) = b;
  side_[k] = equality ? ActiveSide::Equality : (sign > 0 ? ActiveSide::Lower : ActiveSide::Upper);
  ++q_;
}

void DenseQpSolver::dropActive(int j) {
  const int n = n_, q = q_;
  side_[actIdx_[j]] = ActiveSide::Inactive;
  // Delete column j of R; the Hessenberg part left behind is re-triangularised by rotations
  // on rows (c, c + 1) of R, i.e. on columns (c, c + 1) of J.
  for (int c = j; c < q - 1; ++c) {
    R_.col(c).head(c + 2) = R_.col(c + 1).head(c + 2);
    actIdx_[c] = actIdx_[c + 1];
    actSign_[c] = actSign_[c + 1];
    actEq_[c] = actEq_[c + 1];
    u_(c) = u_(c + 1);
    bAct_(c) = bAct_(c + 1);
  }
  for (int c = j; c < q - 1; ++c) {
    const double b2 = R_(c + 1, c);
    if (b2 == 0.0) continue;
    double cs, sn;
    R_(c, c) = givens(R_(c, c), b2, cs, sn);
    R_(c + 1, c) = 0.0;
    for (int k = c + 1; k < q - 1; ++k) {
      const double ra = R_(c, k), rb = R_(c + 1, k);
      R_(c, k) = cs * ra + sn * rb;
      R_(c + 1, k) = cs * rb - sn * ra;
    }
    rotateColumns(J_.col(c).data(), J_.col(c + 1).data(), n, cs, sn);
  }
  --q_;
}

void DenseQpSolver::backSolveR(VecX& y) const {
  for (int i = q_ - 1; i >= 0; --i) {
    const double yi = y(i) / R_(i, i);
    y(i) = yi;
    y.head(i) -= yi * R_.col(i).head(i);
  }
}

void DenseQpSolver::solveEqp(const VecX& gv, const VecX& bv, VecX& xo, VecX& uo) {
  // Minimiser of 1/2 x^T H x + gv^T x on N^T x = bv and its multipliers (H x + gv = N u):
  //   x = J1 R^-T bv - J2 J2^T gv,   u = R^-1 (R^-T bv + J1^T gv).
  const int n = n_, q = q_;
  w_.noalias() = J_.transpose() * gv;
  for (int i = 0; i < q; ++i) v_(i) = (bv(i) - R_.col(i).head(i).dot(v_.head(i))) / R_(i, i);
  tmp_.head(q) = v_.head(q);
  tmp_.tail(n - q) = -w_.tail(n - q);
  xo.noalias() = J_ * tmp_;
  uo.head(q) = v_.head(q) + w_.head(q);
  backSolveR(uo);
}

}  // namespace tubempc
