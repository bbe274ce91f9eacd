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

// y(0:len) -= a x(0:len); restrict-qualified, so it vectorises without an alias check.
inline void subtractScaled(double* __restrict y, const double* __restrict x, int len, double a) {
  for (int i = 0; i < len; ++i) y[i] -= a * x[i];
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
  // Index j is coupled if column j of the upper triangle has a nonzero above the diagonal or
  // row j does (NaN counts as nonzero). One pass down the columns (contiguous), four entries
  // per test; only a column with a nonzero is walked entry by entry to mark its rows.
  std::fill(coupled_.begin(), coupled_.end(), static_cast<std::uint8_t>(!opt_.exploitStructure));
  for (int j = 1; j < n_ && opt_.exploitStructure; ++j) {
    const double* hj = H.col(j).data();
    int i = 0;
    while (i + 4 <= j &&
           (hj[i] == 0.0) & (hj[i + 1] == 0.0) & (hj[i + 2] == 0.0) & (hj[i + 3] == 0.0))
      i += 4;
    for (; i < j; ++i)
      if (!(hj[i] == 0.0)) coupled_[i] = coupled_[j] = 1;
  }
  nb_ = 0;
  for (int j = 0; j < n_; ++j)
    if (coupled_[j]) blk_[nb_++] = j;
}

bool DenseQpSolver::factorBlock(const MatXX& H, double pivotMin) {
  const int nb = nb_;
  // Block = L L^T, left-looking: one matrix-vector product per column, which vectorises where
  // the dot-product (Crout) form does not, and unlike Eigen::LLT on a dynamic matrix it needs
  // no blocking buffers. Row j of the block's upper triangle (blk_ ascends) is
  // column j by symmetry.
  for (int j = 0; j < nb; ++j) {
    for (int i = j; i < nb; ++i) L_(i, j) = H(blk_[j], blk_[i]);
    auto lj = L_.col(j).segment(j, nb - j);
    if (j > 0) {
      tmp_.head(j) = L_.row(j).head(j).transpose();  // contiguous copy for the kernel
      lj.noalias() -= L_.block(j, 0, nb - j, j) * tmp_.head(j);
    }
    if (!(lj(0) > pivotMin)) return false;
    const double d = std::sqrt(lj(0));
    lj(0) = d;
    lj.tail(nb - j - 1) /= d;
  }
  return true;
}

void DenseQpSolver::resetJ() {
  // J = L^-T of the block, bordered by columns: with U = L^T = [U11 u; 0 d],
  // U^-1 = [U11^-1, -U11^-1 u / d; 0, 1 / d]. The product runs over the full leading block
  // (its lower part is zero): a plain gemv beat a triangular one and column axpys here.
  // A dense H writes J_ directly; otherwise the block goes to Jb_ and is scattered, with
  // 1 / sqrt(H_ii) (jd_) on the other indices and zeros elsewhere.
  const int nb = nb_;
  MatXX& Jb = nb == n_ ? J_ : Jb_;
  Jb.topLeftCorner(nb, nb).setZero();
  for (int j = 0; j < nb; ++j) {
    const double dinv = 1.0 / L_(j, j);
    Jb(j, j) = dinv;
    if (j > 0) {
      tmp_.head(j) = L_.row(j).head(j).transpose();
      Jb.col(j).head(j).noalias() = Jb.topLeftCorner(j, j) * tmp_.head(j);
      Jb.col(j).head(j) *= -dinv;
    }
  }
  if (nb == n_) return;
  for (int j = 0; j < n_; ++j) {
    J_.col(j).setZero();  // column by column: J_ is dense after the rotations of a solve
    if (!coupled_[j]) J_(j, j) = jd_(j);
  }
  for (int jj = 0; jj < nb; ++jj)
    for (int ii = 0; ii <= jj; ++ii) J_(blk_[ii], blk_[jj]) = Jb_(ii, jj);
}

bool DenseQpSolver::factorize(const MatXX& H) {
  q_ = 0;
  // The relaxed re-solve of the RTI (and any QP on the same H) skips the Cholesky; J = L^-T
  // is rebuilt from L (cheap unless H is dense, and storing it would cost every solve a copy).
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

void DenseQpSolver::dropActive(int j, double* w) {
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
    if (w) rotateColumns(w + c, w + c + 1, 1, cs, sn);  // w = J^T g follows J's columns
  }
  --q_;
}

void DenseQpSolver::backSolveR(VecX& y) const {
  // Column-oriented back substitution in plain loops (the same operations as Eigen's axpy,
  // without its set-up per column, which dominated at q ~ 10).
  double* yp = y.data();
  for (int i = q_ - 1; i >= 0; --i) {
    const double* ri = R_.col(i).data();
    const double yi = yp[i] / ri[i];
    yp[i] = yi;
    subtractScaled(yp, ri, i, yi);
  }
}

void DenseQpSolver::forwardSolveRT(const VecX& b) {
  // v = R^-T b, row by row.
  double* v = v_.data();
  for (int i = 0; i < q_; ++i) {
    const double* ri = R_.col(i).data();
    double acc = 0;
    for (int k = 0; k < i; ++k) acc += ri[k] * v[k];
    v[i] = (b(i) - acc) / ri[i];
  }
}

void DenseQpSolver::eqpPrimal(VecX& xo) {
  // x = J1 v - J2 w2, with v = R^-T b (forwardSolveRT) and w = J^T g.
  tmp_.head(q_) = v_.head(q_);
  tmp_.tail(n_ - q_) = -w_.tail(n_ - q_);
  xo.noalias() = J_ * tmp_;
}

void DenseQpSolver::eqpMultipliers() {
  // v = R^-T b and u = R^-1 (v + w1) for w = J^T g (set by the caller).
  forwardSolveRT(bAct_);
  u_.head(q_) = v_.head(q_) + w_.head(q_);
  backSolveR(u_);
}

void DenseQpSolver::solveEqp(const VecX& gv, const VecX& bv, VecX& xo, VecX& uo) {
  // Minimiser of 1/2 x^T H x + gv^T x on N^T x = bv and its multipliers (H x + gv = N u):
  //   x = J1 R^-T bv - J2 J2^T gv,   u = R^-1 (R^-T bv + J1^T gv).
  w_.noalias() = J_.transpose() * gv;
  forwardSolveRT(bv);
  eqpPrimal(xo);
  uo.head(q_) = v_.head(q_) + w_.head(q_);
  backSolveR(uo);
}

}  // namespace tubempc
