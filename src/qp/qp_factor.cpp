// Factorisation and working-set updates of DenseQpSolver (Goldfarb-Idnani 1983).
//
// Invariants, with N the q active normals (columns, signed so that n^T x >= b):
//   H = L L^T (L lower triangular),  J = L^-T Q (Q orthogonal),  J^T N = [R; 0],
// R q x q upper triangular. Then H^-1 = J J^T, J1 = J(:, 0:q) spans the active normals in the
// H^-1 metric and J2 = J(:, q:n) spans their null space. Constraints enter and leave by plane
// rotations applied to the columns of J (and rows of R), O(n (n - q)) per change.
#include <cmath>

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

// c, s of the rotation zeroing b against a; returns h = |(a, b)|. The operands are entries
// of J^T n or R, far from overflow, so the plain formula beats std::hypot.
inline double givens(double a, double b, double& c, double& s) {
  const double h = std::sqrt(a * a + b * b);
  c = a / h;
  s = b / h;
  return h;
}

}  // namespace

bool DenseQpSolver::factorize(const MatXX& H) {
  const int n = n_;
  double maxDiag = 0;
  for (int j = 0; j < n; ++j) maxDiag = std::max(maxDiag, H(j, j));
  if (!(maxDiag > 0)) return false;
  const double pivotMin = opt_.pdTol * maxDiag;
  // H = L L^T, left-looking: one matrix-vector product per column. Measured 2.4x faster than
  // the dot-product (Crout) form at n = 105, and unlike Eigen::LLT on a dynamic matrix it
  // needs no blocking buffers. The upper triangle of H is read (row j = column j by symmetry).
  for (int j = 0; j < n; ++j) {
    auto lj = L_.col(j).tail(n - j);
    lj = H.row(j).tail(n - j).transpose();
    if (j > 0) {
      tmp_.head(j) = L_.row(j).head(j).transpose();  // contiguous copy for the kernel
      lj.noalias() -= L_.block(j, 0, n - j, j) * tmp_.head(j);
    }
    if (!(lj(0) > pivotMin)) return false;
    const double d = std::sqrt(lj(0));
    lj(0) = d;
    lj.tail(n - j - 1) /= d;
  }
  // J = L^-T, bordered by columns: with U = L^T = [U11 u; 0 d],
  // U^-1 = [U11^-1, -U11^-1 u / d; 0, 1 / d]. The product runs over the full leading block
  // (its lower part is zero): a plain gemv beat a triangular one and column axpys here.
  J_.setZero();
  for (int j = 0; j < n; ++j) {
    const double dinv = 1.0 / L_(j, j);
    J_(j, j) = dinv;
    if (j > 0) {
      tmp_.head(j) = L_.row(j).head(j).transpose();
      J_.col(j).head(j).noalias() = J_.topLeftCorner(j, j) * tmp_.head(j);
      J_.col(j).head(j) *= -dinv;
    }
  }
  q_ = 0;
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
  // Rotate d(q+1:n) into d(q), bottom up; J's columns follow so that J^T n stays d.
  for (int i = n - 1; i > q; --i) {
    const double b2 = d_(i);
    if (b2 == 0.0) continue;  // cheap skip: bound normals often hit zeros of a triangular J
    double c, s;
    d_(i - 1) = givens(d_(i - 1), b2, c, s);
    d_(i) = 0.0;
    rotateColumns(J_.col(i - 1).data(), J_.col(i).data(), n, c, s);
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
