// DenseQpSolver: input checks, warm start and the Goldfarb-Idnani dual active-set loop.
// Factor updates live in qp_factor.cpp, refinement and KKT checks in qp_kkt.cpp.
#include "tubempc/qp/qp_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tubempc {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// y += a0 c0 + a1 c1 + a2 c2 + a3 c3 (length len): y is loaded and stored once per four
// columns; restrict-qualified, so it vectorises without alias checks.
inline void axpy4(double* __restrict y, const double* __restrict c0, const double* __restrict c1,
                  const double* __restrict c2, const double* __restrict c3, const double* a,
                  int len) {
  const double a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3];
  for (int i = 0; i < len; ++i) y[i] += a0 * c0[i] + a1 * c1[i] + a2 * c2[i] + a3 * c3[i];
}
inline void axpy1(double* __restrict y, const double* __restrict c, double a, int len) {
  for (int i = 0; i < len; ++i) y[i] += a * c[i];
}

// s += A dx over the nonzero entries of dx, four columns at a time (docs/qp.md, "Row
// values").
void addColumns(const MatXX& A, const VecX& dx, VecX& s) {
  const int n = static_cast<int>(A.cols()), nc = static_cast<int>(A.rows());
  const double* cols[4];
  double a[4];
  int cnt = 0;
  for (int k = 0; k < n; ++k) {
    if (dx(k) == 0.0) continue;
    cols[cnt] = A.col(k).data();
    a[cnt] = dx(k);
    if (++cnt == 4) {
      axpy4(s.data(), cols[0], cols[1], cols[2], cols[3], a, nc);
      cnt = 0;
    }
  }
  for (int j = 0; j < cnt; ++j) axpy1(s.data(), cols[j], a[j], nc);
}

// The inactive constraint (bounds first, then rows of A) farthest past its bound, measured
// as distance to its hyperplane, among those violated by more than primalTol (|a_k| +
// |bound|); the first of equal scores wins. -1 if none. Bounds and rows in separate loops:
// a bound's value is x_k and its norm 1.
int mostViolated(const DenseQp& qp, const ActiveSide* side, const VecX& x, const VecX& s,
                 const VecX& rowNorm, double tol, int& sign) {
  const int n = qp.nv(), nc = qp.nc();
  int p = -1;
  double best = 0.0;
  for (int k = 0; k < n; ++k) {
    if (side[k] != ActiveSide::Inactive) continue;
    const double lo = qp.lb(k), hi = qp.ub(k);
    const double vLo = lo - x(k), vHi = x(k) - hi;  // -inf / NaN-free: bounds are not NaN
    if (vLo > tol * (1.0 + std::abs(lo))) {
      if (vLo > best) best = vLo, p = k, sign = 1;
    } else if (vHi > tol * (1.0 + std::abs(hi))) {
      if (vHi > best) best = vHi, p = k, sign = -1;
    }
  }
  for (int r = 0; r < nc; ++r) {
    if (side[n + r] != ActiveSide::Inactive) continue;
    const double nrm = rowNorm(r), lo = qp.lbA(r), hi = qp.ubA(r);
    const double vLo = lo - s(r), vHi = s(r) - hi;
    if (vLo > tol * (nrm + std::abs(lo))) {
      const double score = nrm > 0 ? vLo / nrm : kInf;
      if (score > best) best = score, p = n + r, sign = 1;
    } else if (vHi > tol * (nrm + std::abs(hi))) {
      const double score = nrm > 0 ? vHi / nrm : kInf;
      if (score > best) best = score, p = n + r, sign = -1;
    }
  }
  return p;
}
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
  role_.assign(n + nc, 0);
  Aw_ = MatXX::Zero(n, n);
}

void DenseQpSolver::setWarmStart(const QpSolution& sol) {
  if (static_cast<int>(sol.boundSet.size()) != n_ || static_cast<int>(sol.constrSet.size()) != nc_)
    return;
  std::copy(sol.boundSet.begin(), sol.boundSet.end(), warm_.begin());
  std::copy(sol.constrSet.begin(), sol.constrSet.end(), warm_.begin() + n_);
  haveWarm_ = true;
  prepared_ = false;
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
  if ((st == QpStatus::Infeasible || st == QpStatus::IterationLimit) && haveIterate_) {
    computeStationarity(qp);  // diagnostics only
    computeResiduals(qp);
  }
  if (st != QpStatus::InvalidInput) writeSolution(qp, sol);
  sol.info = info_;
  if (st == QpStatus::Optimal) {
    std::copy(side_.begin(), side_.end(), warm_.begin());
    haveWarm_ = true;
  }
  return st;
}

bool DenseQpSolver::sizesMatch(const DenseQp& qp) const {
  return qp.H.rows() == n_ && qp.H.cols() == n_ && qp.g.size() == n_ && qp.lb.size() == n_ &&
         qp.ub.size() == n_ && qp.A.rows() == nc_ && qp.A.cols() == n_ && qp.lbA.size() == nc_ &&
         qp.ubA.size() == nc_;
}

bool DenseQpSolver::checkMatrices(const DenseQp& qp) {
  // Squared row norms of A, column by column. A finite sum of squares proves its row finite,
  // so A's finiteness scan only runs over rows whose sum is not (bad data or overflow).
  rowNorm_.setZero();
  for (int j = 0; j < n_; ++j) rowNorm_ += qp.A.col(j).cwiseAbs2();
  if (opt_.checkFinite) {
    // Upper triangle of H only: that is all the solver reads.
    for (int j = 0; j < n_; ++j)
      if (!qp.H.col(j).head(j + 1).allFinite()) return false;
    for (int r = 0; r < nc_; ++r)
      if (!std::isfinite(rowNorm_(r)) && !qp.A.row(r).allFinite()) return false;
  }
  rowNorm_ = rowNorm_.cwiseSqrt();
  return true;
}

QpStatus DenseQpSolver::checkVectors(const DenseQp& qp) const {
  if (opt_.checkFinite &&
      (!qp.g.allFinite() || qp.lb.hasNaN() || qp.ub.hasNaN() || qp.lbA.hasNaN() || qp.ubA.hasNaN()))
    return QpStatus::InvalidInput;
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

std::uint8_t DenseQpSolver::startRole(const DenseQp& qp, int k) const {
  // 0: not in the start set, 1: equality, 2: warm inequality with a finite bound (added
  // unless dependent), 3: warm inequality whose side is infinite (skipped).
  const double lo = lower(qp, k), hi = upper(qp, k);
  if (lo == hi) return 1;
  if (!opt_.warmStart || !haveWarm_) return 0;
  const ActiveSide w = warm_[k];
  if (w == ActiveSide::Lower) return std::isfinite(lo) ? 2 : 3;
  if (w == ActiveSide::Upper) return std::isfinite(hi) ? 2 : 3;
  return 0;
}

void DenseQpSolver::addStartSet(const DenseQp& qp) {
  std::fill(side_.begin(), side_.end(), ActiveSide::Inactive);
  q_ = 0;
  info_.warmStartCount = 0;
  for (int k = 0; k < n_ + nc_; ++k) role_[k] = startRole(qp, k);
  // Equalities first: they never leave, and a dependent one is either redundant or caught as
  // a violated row (then infeasible) by the main loop.
  for (int k = 0; k < n_ + nc_; ++k) {
    if (role_[k] != 1) continue;
    loadNormal(qp, k, 1);
    computeD(k, 1);
    if (!dependent()) addActive(k, 1, true, 0.0, lower(qp, k));
  }
  // Warm start: the previous active inequalities, kept only while still meaningful.
  for (int k = 0; k < n_ + nc_; ++k) {
    if (role_[k] != 2) continue;
    const int sign = warm_[k] == ActiveSide::Lower ? 1 : -1;
    loadNormal(qp, k, sign);
    computeD(k, sign);
    if (dependent()) continue;
    addActive(k, sign, false, 0.0, sign > 0 ? lower(qp, k) : -upper(qp, k));
    ++info_.warmStartCount;
  }
}

void DenseQpSolver::finishStartSet(const DenseQp& qp) {
  // x = minimiser on the working set. Negative inequality multipliers mean the guess is not
  // dual feasible: drop the most negative one and recompute until it is (then the pair is a
  // valid Goldfarb-Idnani start). Cold start: x = -H^-1 g, q = equalities only.
  // The multipliers u = R^-1 (R^-T b + J1^T g) need w = J^T g, and a drop rotates J's
  // columns, so it rotates w the same way (dropActive): one J^T g and one J v per solve,
  // O(q^2) per drop, instead of the two O(n^2) products of solveEqp() per drop
  // (docs/qp.md, "Warm start").
  w_.noalias() = J_.transpose() * qp.g;
  for (;;) {
    eqpMultipliers();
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
    dropActive(worst, w_.data());
    ++info_.iterations;
  }
  eqpPrimal(x_);  // v = R^-T b from eqpMultipliers()
}

QpPrepareStatus DenseQpSolver::prepare(const DenseQp& qp) {
  prepared_ = false;
  if (!sizesMatch(qp) || !checkMatrices(qp) || !factorize(qp.H))
    return QpPrepareStatus::InvalidInput;
  // The start set's factor depends on the bounds only through role_ (which rows enter);
  // their values enter bAct_, which solve() fills from its own qp.
  const int warmCount = info_.warmStartCount;  // info_ belongs to the last solve
  addStartSet(qp);
  prepWarmCount_ = info_.warmStartCount;
  info_.warmStartCount = warmCount;
  prepQ_ = q_;
  for (int j = 0; j < q_; ++j)
    if (actIdx_[j] >= n_) Aw_.col(j) = qp.A.row(actIdx_[j] - n_).transpose();
  prepQp_ = &qp;
  prepared_ = true;
  return QpPrepareStatus::Ready;
}

bool DenseQpSolver::preparedFor(const DenseQp& qp) const {
  // O(n^2 / 2) for H (it stops at the first difference), O(q n) for the rows of A in the
  // prepared set and O(n + nc) for the roles: small against the factor they stand for.
  if (!prepared_ || &qp != prepQp_ || !sameHessian(qp.H)) return false;
  for (int j = 0; j < prepQ_; ++j)
    if (actIdx_[j] >= n_ && qp.A.row(actIdx_[j] - n_).transpose() != Aw_.col(j)) return false;
  for (int k = 0; k < n_ + nc_; ++k)
    if (startRole(qp, k) != role_[k]) return false;
  return true;
}

QpStatus DenseQpSolver::run(const DenseQp& qp) {
  q_ = 0;
  haveIterate_ = false;
  sAtX_ = false;
  x_.setZero();
  // A preparation is used once: the steps below change J_ and R_ in place.
  if (!sizesMatch(qp)) {
    prepared_ = false;
    return QpStatus::InvalidInput;
  }
  const bool usePrepared = preparedFor(qp);
  prepared_ = false;
  if (!usePrepared && !checkMatrices(qp)) return QpStatus::InvalidInput;
  if (const QpStatus st = checkVectors(qp); st != QpStatus::Optimal) return st;
  if (usePrepared) {
    // The prepared slots with this qp's bounds, as addStartSet() would have set them.
    q_ = prepQ_;
    info_.warmStartCount = prepWarmCount_;
    info_.prepared = true;
    for (int j = 0; j < q_; ++j) {
      const int k = actIdx_[j];
      bAct_(j) = actSign_[j] > 0 ? lower(qp, k) : -upper(qp, k);
      u_(j) = 0.0;
    }
  } else {
    if (!factorize(qp.H)) return QpStatus::InvalidInput;
    addStartSet(qp);
  }
  finishStartSet(qp);
  haveIterate_ = true;

  const double tol = opt_.primalTol;
  // Row values s = A x: one product here, then s += A dx before each scan, dx the steps
  // since the last scan on the free variables only (docs/qp.md, "Row values").
  if (nc_ > 0) s_.noalias() = qp.A * x_;
  sAtX_ = true;
  dx_.setZero();
  bool pending = false;  // dx_ holds steps not yet in s_
  for (;;) {
    if (pending) {
      addColumns(qp.A, dx_, s_);
      dx_.setZero();
      pending = false;
    }
    // Most violated constraint, measured as distance to its hyperplane.
    int sign = 0;
    const int p = mostViolated(qp, side_.data(), x_, s_, rowNorm_, tol, sign);
    if (p < 0) {
      // The final checks reuse A x: exact again (the updates drift by ulps), as before.
      if (nc_ > 0 && !sAtX_) s_.noalias() = qp.A * x_;
      sAtX_ = true;
      break;
    }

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
      if (t != 0.0) {
        // z = J2 J2^T n_p is zero, to round-off, at every active bound: only the free
        // variables move the rows.
        for (int k = 0; k < n_; ++k)
          if (side_[k] == ActiveSide::Inactive) dx_(k) += t * z_(k);
        pending = true;
        sAtX_ = false;
      }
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
