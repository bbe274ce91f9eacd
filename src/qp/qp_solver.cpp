// DenseQpSolver: input checks, warm start and the Goldfarb-Idnani dual active-set loop.
// Factor updates live in qp_factor.cpp, refinement and KKT checks in qp_kkt.cpp.
#include "tubempc/qp/qp_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tubempc {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

DenseQpSolver::DenseQpSolver(int nv, int nc, QpOptions options) : n_(nv), nc_(nc), opt_(options) {
  const int n = nv;
  L_ = MatXX::Zero(n, n);
  J_ = MatXX::Zero(n, n);
  Jb_ = MatXX::Zero(n, n);
  jd_ = VecX::Zero(n);
  Hlast_ = MatXX::Zero(n, n);
  blk_.assign(n, 0);
  coupled_.assign(n, 0);
  R_ = MatXX::Zero(n, n);
  for (VecX* v : {&d_, &z_, &r_, &np_, &x_, &u_, &bAct_, &w_, &v_, &tmp_, &dx_, &du_, &res_, &rp_,
                  &hx_, &aty_})
    *v = VecX::Zero(n);
  s_ = VecX::Zero(nc);
  rowNorm_ = VecX::Zero(nc);
  actIdx_.assign(n, 0);
  actSign_.assign(n, 0);
  actEq_.assign(n, 0);
  side_.assign(n + nc, ActiveSide::Inactive);
  warm_.assign(n + nc, ActiveSide::Inactive);
}

void DenseQpSolver::setWarmStart(const QpSolution& sol) {
  if (static_cast<int>(sol.boundSet.size()) != n_ || static_cast<int>(sol.constrSet.size()) != nc_)
    return;
  std::copy(sol.boundSet.begin(), sol.boundSet.end(), warm_.begin());
  std::copy(sol.constrSet.begin(), sol.constrSet.end(), warm_.begin() + n_);
  haveWarm_ = true;
}

QpStatus DenseQpSolver::solve(const DenseQp& qp, QpSolution& sol) {
  info_ = QpInfo{};
  const bool solSized = sol.x.size() == n_ && sol.yConstr.size() == nc_ &&
                        sol.yBound.size() == n_ && static_cast<int>(sol.boundSet.size()) == n_ &&
                        static_cast<int>(sol.constrSet.size()) == nc_;
  if (!solSized) {
    info_.status = QpStatus::InvalidInput;
    return QpStatus::InvalidInput;  // writing would resize (allocate)
  }
  const QpStatus st = run(qp);
  info_.status = st;
  info_.activeCount = q_;
  if ((st == QpStatus::Infeasible || st == QpStatus::IterationLimit) && haveIterate_)
    computeResiduals(qp);  // diagnostics only
  if (st != QpStatus::InvalidInput) writeSolution(qp, sol);
  sol.info = info_;
  if (st == QpStatus::Optimal) {
    std::copy(side_.begin(), side_.end(), warm_.begin());
    haveWarm_ = true;
  }
  return st;
}

QpStatus DenseQpSolver::checkInput(const DenseQp& qp) {
  if (qp.H.rows() != n_ || qp.H.cols() != n_ || qp.g.size() != n_ || qp.lb.size() != n_ ||
      qp.ub.size() != n_ || qp.A.rows() != nc_ || qp.A.cols() != n_ || qp.lbA.size() != nc_ ||
      qp.ubA.size() != nc_)
    return QpStatus::InvalidInput;
  // Squared row norms of A, column by column. A finite sum of squares proves its row finite,
  // so A's finiteness scan only runs over rows whose sum is not (bad data or overflow).
  rowNorm_.setZero();
  for (int j = 0; j < n_; ++j) rowNorm_ += qp.A.col(j).cwiseAbs2();
  if (opt_.checkFinite) {
    // Upper triangle of H only: that is all the solver reads.
    for (int j = 0; j < n_; ++j)
      if (!qp.H.col(j).head(j + 1).allFinite()) return QpStatus::InvalidInput;
    if (!qp.g.allFinite()) return QpStatus::InvalidInput;
    for (int r = 0; r < nc_; ++r)
      if (!std::isfinite(rowNorm_(r)) && !qp.A.row(r).allFinite()) return QpStatus::InvalidInput;
    if (qp.lb.hasNaN() || qp.ub.hasNaN() || qp.lbA.hasNaN() || qp.ubA.hasNaN())
      return QpStatus::InvalidInput;
  }
  rowNorm_ = rowNorm_.cwiseSqrt();
  // Crossed bounds are a (trivial) infeasibility, not bad data.
  for (int k = 0; k < n_ + nc_; ++k) {
    const double lo = lower(qp, k), hi = upper(qp, k);
    if (lo > hi || lo == kInf || hi == -kInf) return QpStatus::Infeasible;
  }
  return QpStatus::Optimal;
}

void DenseQpSolver::loadNormal(const DenseQp& qp, int k, int sign) {
  if (k < n_) return;  // bounds never need the explicit normal e_k
  np_ = qp.A.row(k - n_).transpose();
  if (sign < 0) np_ = -np_;
}

void DenseQpSolver::buildWorkingSet(const DenseQp& qp) {
  std::fill(side_.begin(), side_.end(), ActiveSide::Inactive);
  q_ = 0;
  // Equalities first: they never leave, and a dependent one is either redundant or caught as
  // a violated row (then infeasible) by the main loop.
  for (int k = 0; k < n_ + nc_; ++k) {
    const double lo = lower(qp, k);
    if (lo != upper(qp, k)) continue;
    loadNormal(qp, k, 1);
    computeD(k, 1);
    if (!dependent()) addActive(k, 1, true, 0.0, lo);
  }
  // Warm start: the previous active inequalities, kept only while still meaningful.
  if (opt_.warmStart && haveWarm_) {
    for (int k = 0; k < n_ + nc_; ++k) {
      const ActiveSide w = warm_[k];
      if (w != ActiveSide::Lower && w != ActiveSide::Upper) continue;
      const double lo = lower(qp, k), hi = upper(qp, k);
      if (lo == hi) continue;
      const int sign = w == ActiveSide::Lower ? 1 : -1;
      const double bound = sign > 0 ? lo : hi;
      if (!std::isfinite(bound)) continue;
      loadNormal(qp, k, sign);
      computeD(k, sign);
      if (dependent()) continue;
      addActive(k, sign, false, 0.0, sign * bound);
      ++info_.warmStartCount;
    }
  }
  // x = minimiser on the working set. Negative inequality multipliers mean the guess is not
  // dual feasible: drop the most negative one and re-solve until it is (then the pair is a
  // valid Goldfarb-Idnani start). Cold start: x = -H^-1 g, q = equalities only.
  for (;;) {
    solveEqp(qp.g, bAct_, x_, u_);
    // Multipliers within roundoff of zero (weakly active constraints) stay, clamped to 0,
    // so that an optimal warm set is reproduced exactly.
    const double uTiny = 1e-12 * std::max(1.0, q_ > 0 ? u_.head(q_).cwiseAbs().maxCoeff() : 0.0);
    int worst = -1;
    double most = -uTiny;
    for (int j = 0; j < q_; ++j)
      if (!actEq_[j] && u_(j) < most) most = u_(j), worst = j;
    if (worst < 0) {
      for (int j = 0; j < q_; ++j)
        if (!actEq_[j] && u_(j) < 0) u_(j) = 0.0;
      break;
    }
    dropActive(worst);
    ++info_.iterations;
  }
}

QpStatus DenseQpSolver::run(const DenseQp& qp) {
  q_ = 0;
  haveIterate_ = false;
  x_.setZero();
  if (const QpStatus st = checkInput(qp); st != QpStatus::Optimal) return st;
  if (!factorize(qp.H)) return QpStatus::InvalidInput;
  buildWorkingSet(qp);
  haveIterate_ = true;

  const int m = n_ + nc_;
  const double tol = opt_.primalTol;
  for (;;) {
    // Most violated constraint, measured as distance to its hyperplane.
    if (nc_ > 0) s_.noalias() = qp.A * x_;
    int p = -1, sign = 0;
    double best = 0.0;
    for (int k = 0; k < m; ++k) {
      if (side_[k] != ActiveSide::Inactive) continue;
      const double val = k < n_ ? x_(k) : s_(k - n_);
      const double nrm = k < n_ ? 1.0 : rowNorm_(k - n_);
      const double lo = lower(qp, k), hi = upper(qp, k);
      const double vLo = lo - val, vHi = val - hi;  // -inf / NaN-free: bounds are not NaN
      if (vLo > tol * (nrm + std::abs(lo))) {
        const double score = nrm > 0 ? vLo / nrm : kInf;
        if (score > best) best = score, p = k, sign = 1;
      } else if (vHi > tol * (nrm + std::abs(hi))) {
        const double score = nrm > 0 ? vHi / nrm : kInf;
        if (score > best) best = score, p = k, sign = -1;
      }
    }
    if (p < 0) break;

    const double lo = lower(qp, p), hi = upper(qp, p);
    const bool eq = lo == hi;
    const double bp = sign > 0 ? lo : -hi;  // n_p^T x >= bp with n_p = sign * a_p
    loadNormal(qp, p, sign);
    double up = 0.0;  // multiplier of p accumulated over partial steps
    for (;;) {
      if (info_.iterations >= opt_.maxIterations) return QpStatus::IterationLimit;
      ++info_.iterations;
      computeD(p, sign);
      const bool dep = dependent();
      const int q = q_;
      // Dual step direction r = R^-1 J1^T n_p, and the blocking active inequality.
      r_.head(q) = d_.head(q);
      backSolveR(r_);
      double t1 = kInf;
      int jb = -1;
      const double rTiny = 1e-14 * (q > 0 ? r_.head(q).cwiseAbs().maxCoeff() : 0.0);
      for (int j = 0; j < q; ++j) {
        if (actEq_[j] || !(r_(j) > rTiny)) continue;
        const double t = std::max(0.0, u_(j)) / r_(j);  // roundoff may leave u_j = -0
        if (t < t1) t1 = t, jb = j;
      }
      if (dep) {
        // n_p is a combination of active normals: no primal move possible. If no active
        // inequality can give way the dual is unbounded, i.e. the primal is infeasible.
        if (jb < 0) return QpStatus::Infeasible;
        u_.head(q) -= t1 * r_.head(q);
        up += t1;
        dropActive(jb);
        continue;
      }
      z_.noalias() = J_.rightCols(n_ - q) * d_.tail(n_ - q);  // primal step direction
      const double valp = p < n_ ? sign * x_(p) : np_.dot(x_);
      const double t2 = std::max(0.0, (bp - valp) / d_.tail(n_ - q).squaredNorm());
      const double t = std::min(t1, t2);
      x_ += t * z_;
      u_.head(q) -= t * r_.head(q);
      up += t;
      if (t2 <= t1) {  // full step: p becomes active
        addActive(p, sign, eq, up, bp);
        break;
      }
      dropActive(jb);  // partial step: a blocking constraint leaves, p stays the target
    }
  }
  refine(qp);
  return computeResiduals(qp) ? QpStatus::Optimal : QpStatus::NumericalError;
}

}  // namespace tubempc
