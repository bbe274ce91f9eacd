// DenseQpSolver: iterative refinement of the final working-set KKT system, KKT residuals and
// the acceptance test that keeps a numerically broken result from being reported Optimal.
#include <algorithm>
#include <cmath>

#include "tubempc/qp/qp_solver.hpp"

namespace tubempc {

void DenseQpSolver::hessianTimesX(const MatXX& H) {
  // H x from the upper triangle (the only part the solver reads). Dense H column by column;
  // otherwise the diagonal plus the coupled block found by factorize() for this H.
  // Plain loops: at the CE size (n = 18) Eigen's per-column segment set-up cost more than
  // the arithmetic (docs/qp.md, "Preparation and feedback").
  if (nb_ == n_) {
    const double* x = x_.data();
    double* hx = hx_.data();
    for (int j = 0; j < n_; ++j) {
      const double* hj = H.col(j).data();
      const double xj = x[j];
      double acc = 0;
      for (int i = 0; i < j; ++i) {
        hx[i] += hj[i] * xj;
        acc += hj[i] * x[i];
      }
      hx[j] = acc + hj[j] * xj;  // the later columns add to it
    }
    return;
  }
  hx_ = H.diagonal().cwiseProduct(x_);
  const double* x = x_.data();
  double* hx = hx_.data();
  for (int jj = 1; jj < nb_; ++jj) {
    const int j = blk_[jj];
    const double* hj = H.col(j).data();
    const double xj = x[j];
    double acc = 0;
    for (int ii = 0; ii < jj; ++ii) {
      const int i = blk_[ii];
      hx[i] += hj[i] * xj;
      acc += hj[i] * x[i];
    }
    hx[j] += acc;
  }
}

void DenseQpSolver::computeStationarity(const DenseQp& qp) {
  // y = -sign * u turns the internal n^T x >= b multipliers into the documented convention.
  // A^T y runs over the active rows only (the others have y = 0): O(q n) instead of O(nc n).
  aty_.setZero();
  for (int j = 0; j < q_; ++j) {
    const int k = actIdx_[j];
    const double y = -actSign_[j] * u_(j);
    if (k < n_)
      aty_(k) += y;
    else
      aty_.noalias() += y * qp.A.row(k - n_).transpose();
  }
  hessianTimesX(qp.H);
  res_ = hx_ + qp.g + aty_;
  statScale_ = std::max({1.0, hx_.lpNorm<Eigen::Infinity>(), qp.g.lpNorm<Eigen::Infinity>(),
                         aty_.lpNorm<Eigen::Infinity>()});
}

void DenseQpSolver::refine(const DenseQp& qp) {
  // x and u come from many rank-one updates; one Newton step on the working-set KKT system
  // with the same factors removes the accumulated error (the factors are accurate to about
  // cond(H) eps, so each sweep gains that factor). A sweep only runs while the residual is
  // above round-off level: usually the first check already passes, and the stationarity
  // residual of the final x is the one computeResiduals() reports (docs/qp.md, step 6).
  for (int it = 0;; ++it) {
    computeStationarity(qp);
    if (it >= opt_.refinementSteps) break;
    for (int j = 0; j < q_; ++j) {
      const int k = actIdx_[j];
      const double val = k < n_ ? x_(k) : (sAtX_ ? s_(k - n_) : qp.A.row(k - n_).dot(x_));
      rp_(j) = bAct_(j) - actSign_[j] * val;
    }
    if (res_.lpNorm<Eigen::Infinity>() <= 1e-15 * statScale_ &&
        (q_ == 0 || rp_.head(q_).lpNorm<Eigen::Infinity>() <=
                        1e-15 * (1.0 + bAct_.head(q_).lpNorm<Eigen::Infinity>())))
      break;
    solveEqp(res_, rp_, dx_, du_);
    x_ += dx_;
    u_.head(q_) += du_.head(q_);
    sAtX_ = false;
  }
}

bool DenseQpSolver::computeResiduals(const DenseQp& qp) {
  // res_ and statScale_ belong to x_ (computeStationarity() just ran); s_ = A x is reused
  // when x_ has not moved since the main loop's last scan.
  info_.stationarity = res_.lpNorm<Eigen::Infinity>();
  if (nc_ > 0 && !sAtX_) s_.noalias() = qp.A * x_;
  sAtX_ = true;
  const double xNorm = x_.lpNorm<Eigen::Infinity>();
  double primal = 0, primalScaled = 0;
  for (int k = 0; k < n_ + nc_; ++k) {
    const double val = k < n_ ? x_(k) : s_(k - n_);
    const double nrm = k < n_ ? 1.0 : rowNorm_(k - n_);
    const double lo = lower(qp, k), hi = upper(qp, k);
    const double vLo = lo - val, vHi = val - hi;
    if (vLo > primal) primal = vLo;
    if (vHi > primal) primal = vHi;
    if (vLo > 0) primalScaled = std::max(primalScaled, vLo / (1 + std::abs(lo) + nrm * xNorm));
    if (vHi > 0) primalScaled = std::max(primalScaled, vHi / (1 + std::abs(hi) + nrm * xNorm));
    if (!(val == val)) primal = primalScaled = NAN;  // NaN x: reject below
  }
  double dual = 0, comp = 0, uNorm = 0;
  for (int j = 0; j < q_; ++j) {
    uNorm = std::max(uNorm, std::abs(u_(j)));
    if (actEq_[j]) continue;
    if (u_(j) < 0) dual = std::max(dual, -u_(j));
    const int k = actIdx_[j];
    const double val = k < n_ ? x_(k) : s_(k - n_);
    comp = std::max(comp, std::abs(u_(j)) * std::abs(bAct_(j) - actSign_[j] * val));
  }
  info_.primalResidual = primal;
  info_.dualResidual = dual;
  info_.complementarity = comp;
  const double tol = opt_.acceptTol;
  return info_.stationarity <= tol * statScale_ && primalScaled <= tol &&
         dual <= tol * std::max(1.0, uNorm);
}

void DenseQpSolver::writeSolution(const DenseQp& qp, QpSolution& sol) const {
  sol.x = x_;
  sol.yBound.setZero();
  sol.yConstr.setZero();
  for (int j = 0; j < q_; ++j) {
    const int k = actIdx_[j];
    const double y = -actSign_[j] * u_(j);
    if (k < n_)
      sol.yBound(k) += y;
    else
      sol.yConstr(k - n_) += y;
  }
  for (int k = 0; k < n_ + nc_; ++k) {
    const ActiveSide a = lower(qp, k) == upper(qp, k) ? ActiveSide::Equality : side_[k];
    if (k < n_)
      sol.boundSet[k] = a;
    else
      sol.constrSet[k - n_] = a;
  }
}

}  // namespace tubempc
