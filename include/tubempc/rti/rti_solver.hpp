// The real-time iteration (method section 7): multiple shooting with RK4 sensitivities,
// Gauss-Newton / exact-cost Hessian, constraints linearised at every integrator node,
// condensing onto the controls, one dense QP, and the preparation / feedback split.
//
//   prepare():      integrate every interval with sensitivities, evaluate costs and
//                   constraints at every node, condense. Everything but the measurement.
//   feedback(x):    embed x into x_0, finish the QP vectors (a few matrix-vector products),
//                   solve the QP, take the step. The first control is then u(0).
//   shift():        move the horizon one interval forward (warm start of the next sample).
//   sqp(x):         iterate prepare + feedback to convergence (validation, initialisation).
//
// Condensing: with dx_0 the embedding offset and dU the stacked control steps,
//   dx_k = Mx_k dx_0 + Mu_k dU + e_k    (e_k from the multiple-shooting gaps)
// and every node quantity phi(x_ks, u_k) linearises to phi + Jx S_ks [dx_k; du_k] + Ju du_k.
// The QP is  min 1/2 dU^T H dU + (g0 + Gx dx_0)^T dU  s.t.  blo - Cx dx_0 <= A dU <= bhi - Cx dx_0,
// ulo - u <= dU <= uhi - u; feedback() only forms the dx_0 terms.
//
// Real-time discipline: all workspace is allocated in the constructor; prepare(), feedback()
// and shift() allocate nothing, throw nothing and print nothing (tests/rti proves it).
// "method" = docs/method.md, the project's method page.
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

#include "tubempc/core/product.hpp"
#include "tubempc/core/simd.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/integrator/rk4_sensitivity.hpp"
#include "tubempc/ocp/ocp.hpp"
#include "tubempc/qp/qp_solver.hpp"
#include "tubempc/rti/rti_options.hpp"

namespace tubempc {

template <OcpProblem P>
class RtiSolver {
 public:
  /// Sizes every workspace from the problem's dimensions (the only place that allocates).
  /// The problem must outlive the solver.
  RtiSolver(const P& problem, const RtiOptions& opt = {})
      : p_(problem),
        d_(problem.dims()),
        opt_(opt),
        nU_(d_.N * d_.nu),
        nc_(d_.N * (d_.steps + 1) * d_.nh + d_.nhT),
        rk_(d_.nx, d_.nu),
        qp_(nU_, nc_),
        sol_(nU_, nc_),
        qpSolver_(nU_, nc_, opt.qp),
        radius_(opt.trustRadius) {
    const int nx = d_.nx, nu = d_.nu, S = d_.steps;
    x_.assign(d_.N + 1, VecX::Zero(nx));
    u_.assign(d_.N, VecX::Zero(nu));
    xn_.assign(d_.N * (S + 1), VecX::Zero(nx));
    Sn_.assign(d_.N * (S + 1), RowMat::Zero(nx, nx + nu));
    // Each interval's first sensitivity is [I 0] (the RK4 steps write the later ones only).
    for (int k = 0; k < d_.N; ++k) Sn_[k * (S + 1)].leftCols(nx).setIdentity();
    // [Mx_k Mu_k]: T_0 = [I 0] for good; the columns of later controls stay zero.
    T_.assign(d_.N + 1, RowMat::Zero(nx, nx + nU_));
    T_[0].leftCols(nx).setIdentity();
    e_.assign(d_.N + 1, VecX::Zero(nx));
    gap_.assign(d_.N, VecX::Zero(nx));
    node_ = NodeEval(nx, nu, d_.nr, d_.nh);
    term_ = NodeEval(nx, nu, d_.nrT, d_.nhT);
    Gx_ = MatXX::Zero(nU_, nx);
    g0_ = VecX::Zero(nU_);
    Cx_ = MatXX::Zero(nc_, nx);
    b0lo_ = VecX::Zero(nc_);
    b0hi_ = VecX::Zero(nc_);
    const int rows = std::max({d_.nr, d_.nh, d_.nrT, d_.nhT, 1});
    pulled_ = RowMat::Zero(rows, nx + nU_);
    pulledOffset_ = VecX::Zero(rows);
    cols_.assign(2 * nx, 0);  // two rows' entries: pullBack compares a row with the previous
    vals_.assign(2 * nx, 0.0);
    pCols_.assign(nx, 0);
    pVals_.assign(nx, 0.0);
    jxS_ = VecX::Zero(nx + nu);
    smoothU_ = MatXX::Zero(nx + nu, nU_);
    smoothX0_ = MatXX::Zero(nx + nu, nx);
    smoothOffset_ = VecX::Zero(nx + nu);
    smoothHOffset_ = VecX::Zero(nx + nu);
    smoothGrad_ = VecX::Zero(nx + nu);
    B_ = MatXX::Zero(nU_, nU_);
    gLold_ = VecX::Zero(nU_);
    gLnew_ = VecX::Zero(nU_);
    sB_ = VecX::Zero(nU_);
    yB_ = VecX::Zero(nU_);
    Bs_ = VecX::Zero(nU_);
    yC_ = VecX::Zero(nc_);
    smoothHU_ = MatXX::Zero(nx + nu, nU_);
    smoothHX0_ = MatXX::Zero(nx + nu, nx);
    ru_ = VecX::Zero(d_.nru);
    Jru_ = MatXX::Zero(d_.nru, nu);
    dx0_ = VecX::Zero(nx);
    x0new_ = VecX::Zero(nx);
    xr_ = VecX::Zero(nx);
    uOld_.assign(d_.N, VecX::Zero(nu));
    xOld_.assign(d_.N + 1, VecX::Zero(nx));
    lsRows_ = Eigen::ArrayXi::Zero(rows);
    // Optional fixed pattern of [F_x F_u] (ocp/ocp.hpp): no scan of F_x at every RK4 stage.
    if constexpr (requires { problem.dynamicsSparsity(); }) {
      const MatXX& pattern = problem.dynamicsSparsity();
      if (pattern.rows() == nx && pattern.cols() == nx + nu) rk_.setPattern(pattern);
    }
  }

  const OcpDims& dims() const { return d_; }
  const RtiOptions& options() const { return opt_; }
  const RtiInfo& info() const { return info_; }

  /// Sets the linearisation point: nodes and controls (e.g. from an initial guess).
  void setTrajectory(const std::vector<VecX>& x, const std::vector<VecX>& u) {
    for (int k = 0; k <= d_.N; ++k) x_[k] = x[k];
    for (int k = 0; k < d_.N; ++k) u_[k] = u[k];
    prepared_ = false;
  }
  /// Sets the controls and rolls the nodes out from embed(xm). False if the rollout fails.
  bool setControls(const VecX& xm, const std::vector<VecX>& u) {
    for (int k = 0; k < d_.N; ++k) u_[k] = u[k];
    p_.embed(xm, x_[0]);
    prepared_ = false;
    return rollout();
  }
  const std::vector<VecX>& nodes() const { return x_; }
  const std::vector<VecX>& controls() const { return u_; }
  /// State at node s of interval k of the last preparation (s = 0..steps).
  const VecX& nodeState(int k, int s) const { return xn_[k * (d_.steps + 1) + s]; }
  const QpSolution& qpSolution() const { return sol_; }
  const DenseQp& qp() const { return qp_; }

  /// Preparation phase. Returns Ok or the reason it could not linearise.
  RtiStatus prepare() {
    Stopwatch total;
    prepared_ = false;
    info_ = RtiInfo{};
    const int N = d_.N, S = d_.steps, nx = d_.nx, nu = d_.nu;
    const double h = d_.h();
    const auto dyn = dynamics();
    // 1. Integration and sensitivities, interval by interval from each node.
    Stopwatch sw;
    rk_.verifyNext();  // one stage per preparation checks a fixed pattern of F_x
    for (int k = 0; k < N; ++k) {
      const int b = k * (S + 1);
      xn_[b] = x_[k];  // Sn_[b] = [I 0] for good (the constructor's)
      for (int s = 0; s < S; ++s)
        if (!rk_.step(dyn, xn_[b + s], Sn_[b + s], xn_[b + s + 1], Sn_[b + s + 1], u_[k], h))
          return fail(RtiStatus::IntegrationFailed);
      gap_[k] = xn_[b + S] - x_[k + 1];
    }
    info_.tIntegrate = sw.us();

    // 2. Condensing of the state sensitivities: dx_k = Mx_k dx_0 + Mu_k dU + e_k.
    sw.restart();
    // Row r of T_k+1 = [A Mx_k, A Mu_k + B at interval k] sums the rows of T_k that A's row
    // r has nonzeros for, over the columns of x_0 and the earlier controls (docs/solver.md,
    // "Condensing"); the products' sums in the dense products' order, zero terms skipped.
    e_[0].setZero();
    for (int k = 0; k < N; ++k) {
      const RowMat& Sk = Sn_[k * (S + 1) + S];
      const int len = nx + k * nu;
      for (int r = 0; r < nx; ++r) {
        double* out = T_[k + 1].data() + static_cast<Eigen::Index>(r) * ldT();
        const double* a = Sk.data() + static_cast<Eigen::Index>(r) * Sk.cols();
        if (k == 0) {
          std::copy(a, a + nx, out);  // A Mx_0 with Mx_0 = I
        } else {
          const int ne = nonzeros(a, nx, 1, cols_.data(), vals_.data());
          simd::sparseRowProductFew(len, ne, vals_.data(), cols_.data(), T_[k].data(), ldT(), out);
        }
        std::copy(a + nx, a + nx + nu, out + len);  // B
      }
      e_[k + 1].noalias() = Sk.leftCols(nx) * e_[k];
      e_[k + 1] += gap_[k];
    }

    // 3. Costs and constraints at every node, pulled back onto (dx_0, dU).
    qp_.H.setZero();
    g0_.setZero();
    Gx_.setZero();
    double cost = 0;
    int row = 0;
    for (int k = 0; k < N; ++k) {
      for (int s = 0; s <= S; ++s) {
        const int n = k * (S + 1) + s;
        if (!p_.node(k, s, xn_[n], u_[k], node_, true)) return fail(RtiStatus::EvaluationFailed);
        // Cost on s < S (rectangle rule per interval), constraints on every node.
        if (s < S) {
          if (d_.nr > 0) {
            pullBack(k, n, node_.Jr, d_.nr, false);
            accumulateLeastSquares(node_.r, d_.nr, h, (k + 1) * nu);
          }
          accumulateSmooth(k, n, node_, h);
          cost += h * (0.5 * node_.r.squaredNorm() + node_.c);
        }
        if (d_.nh > 0) {
          info_.violation += violation(node_, d_.nh);
          pullBack(k, n, node_.Jh, d_.nh, true);
          storeConstraints(node_, d_.nh, row, (k + 1) * nu);
          row += d_.nh;
        }
      }
      // Control residuals.
      if (d_.nru > 0) {
        if (!p_.controlResidual(k, u_[k], ru_, Jru_)) return fail(RtiStatus::EvaluationFailed);
        qp_.H.block(k * nu, k * nu, nu, nu).noalias() += Jru_.transpose() * Jru_;
        g0_.segment(k * nu, nu).noalias() += Jru_.transpose() * ru_;
        cost += 0.5 * ru_.squaredNorm();
      }
    }
    // Terminal node.
    if (!p_.terminal(x_[N], term_, true)) return fail(RtiStatus::EvaluationFailed);
    if (d_.nrT > 0) {
      pullBackTerminal(term_.Jr, d_.nrT);
      accumulateLeastSquares(term_.r, d_.nrT, 1.0, nU_);
      cost += 0.5 * term_.r.squaredNorm();
    }
    cost += term_.c;
    accumulateSmoothTerminal(term_);
    if (d_.nhT > 0) {
      info_.violation += violation(term_, d_.nhT);
      pullBackTerminal(term_.Jh, d_.nhT);
      storeConstraints(term_, d_.nhT, row, nU_);
      row += d_.nhT;
    }
    // Levenberg-Marquardt (only the upper part of H is read by the QP).
    qp_.H.diagonal().array() += opt_.levenbergMarquardt;
    if (opt_.hessian == HessianKind::Bfgs) updateBfgs();
    for (int k = 0; k < N; ++k) {
      qp_.lb.segment(k * nu, nu) = p_.ulo(k) - u_[k];
      qp_.ub.segment(k * nu, nu) = p_.uhi(k) - u_[k];
      if (opt_.trustRadius > 0) {
        for (int i = 0; i < nu; ++i) {
          const double span = p_.uhi(k)(i) - p_.ulo(k)(i);
          if (!std::isfinite(span) || span <= 0) continue;
          const double r = radius_ * span;
          qp_.lb(k * nu + i) = std::max(qp_.lb(k * nu + i), -r);
          qp_.ub(k * nu + i) = std::min(qp_.ub(k * nu + i), r);
        }
      }
      // A problem may limit the step of strongly nonlinear controls (a trust region).
      if constexpr (requires(VecX & v) { p_.limitStep(0, u_[0], v, v); })
        p_.limitStep(k, u_[k], qp_.lb.segment(k * nu, nu), qp_.ub.segment(k * nu, nu));
    }
    // H and A are final: the QP factorises them and its warm-start working set now, so that
    // feedback() only runs the active-set steps (docs/qp.md, "Preparation and feedback").
    // A failure here shows again, as the QP's status, in feedback().
    qpSolver_.prepare(qp_);
    info_.cost = cost;
    info_.tCondense = sw.us();
    info_.tPrepare = total.us();
    prepared_ = true;
    info_.status = RtiStatus::Ok;
    return RtiStatus::Ok;
  }

  /// Feedback phase for measurement xm (size nxm). On failure the controls and nodes are
  /// left as they were (the caller keeps its previous solution).
  RtiStatus feedback(const VecX& xm) {
    Stopwatch total;
    if (!prepared_) return fail(RtiStatus::NotPrepared);
    if (!xm.allFinite()) return fail(RtiStatus::InvalidMeasurement);
    p_.embed(xm, x0new_);
    dx0_ = x0new_ - x_[0];
    qp_.g = g0_;
    qp_.g.noalias() += Gx_ * dx0_;
    if (nc_ > 0) {
      qp_.lbA = b0lo_;
      qp_.lbA.noalias() -= Cx_ * dx0_;
      qp_.ubA = b0hi_;
      qp_.ubA.noalias() -= Cx_ * dx0_;
    }
    Stopwatch sw;
    QpStatus qs = qpSolver_.solve(qp_, sol_);
    if (qs == QpStatus::Infeasible && opt_.relaxInfeasible && nc_ > 0) {
      qp_.lbA = qp_.lbA.cwiseMin(0.0);
      qp_.ubA = qp_.ubA.cwiseMax(0.0);
      qs = qpSolver_.solve(qp_, sol_);
      info_.relaxed = true;
    }
    info_.tQp = sw.us();
    info_.qpStatus = qs;
    info_.qpIterations = qpSolver_.info().iterations;
    if (qs != QpStatus::Optimal) {
      info_.tFeedback = total.us();
      return fail(RtiStatus::QpFailed);
    }
    const RtiStatus st = takeStep();
    if (opt_.trustRadius > 0)
      radius_ = st == RtiStatus::Ok && info_.stepLength == 1.0
                    ? std::min(2.0 * radius_, opt_.trustRadius)
                    : std::max(0.5 * radius_, opt_.trustRadiusMin);
    if (opt_.hessian == HessianKind::Bfgs && st == RtiStatus::Ok) {
      // Lagrangian gradient at the old point with the new multipliers, and the step.
      yC_ = sol_.yConstr;
      gLold_ = g0_;
      gLold_.noalias() += qp_.A.transpose() * yC_;
      sB_ = info_.stepLength * sol_.x;
      havePair_ = true;
    }
    info_.tFeedback = total.us();
    prepared_ = false;
    info_.status = st;
    return st;
  }

  /// Shifts controls and nodes one interval forward; the last interval repeats its control
  /// and its end node is integrated. The QP warm start is kept (the active set shifts with it
  /// only approximately; the dual active-set solver corrects it).
  RtiStatus shift() {
    const int N = d_.N;
    for (int k = 0; k + 1 < N; ++k) u_[k] = u_[k + 1];
    for (int k = 0; k < N; ++k) x_[k] = x_[k + 1];
    const auto dyn = dynamics();
    for (int s = 0; s < d_.steps; ++s)
      if (!rk_.step(dyn, x_[N], u_[N - 1], d_.h())) return RtiStatus::IntegrationFailed;
    prepared_ = false;
    return RtiStatus::Ok;
  }

  /// Iterates prepare() + feedback(xm) until the step and the gaps are below sqpTol, at most
  /// maxIter times. Returns the last status; iterations() tells how many were taken.
  RtiStatus sqp(const VecX& xm, int maxIter) {
    RtiStatus st = RtiStatus::Ok;
    iterations_ = 0;
    for (int it = 0; it < maxIter; ++it) {
      if ((st = prepare()) != RtiStatus::Ok) return st;
      st = feedback(xm);
      // With a trust region a rejected step is retried from the same point, smaller.
      if (st == RtiStatus::StepRejected && opt_.trustRadius > 0 && radius_ > opt_.trustRadiusMin)
        continue;
      if (st != RtiStatus::Ok) return st;
      ++iterations_;
      double gap = 0;
      for (const auto& g : gap_) gap = std::max(gap, g.cwiseAbs().maxCoeff());
      if (info_.stepNorm < opt_.sqpTol && gap < opt_.sqpTol && info_.stepLength == 1.0) break;
    }
    return st;
  }
  int iterations() const { return iterations_; }

  /// The objective at the linearisation point of the last prepare().
  double cost() const { return info_.cost; }

 private:
  // The problem's dynamics as the callable the integrator takes.
  auto dynamics() const {
    return [this](const VecX& x, const VecX& u, VecX& xd, MatXX* J) {
      return p_.dynamics(x, u, xd, J);
    };
  }

  RtiStatus fail(RtiStatus s) {
    info_.status = s;
    prepared_ = false;
    return s;
  }

  // [Mx_k Mu_k] (row-major, nx x (nx + nU)), and its two parts.
  Eigen::Index ldT() const { return d_.nx + nU_; }
  auto Mx(int k) const { return T_[k].leftCols(d_.nx); }
  auto Mu(int k) const { return T_[k].rightCols(nU_); }

  // The nonzeros of a[0], a[inc], ..., a[(n - 1) inc] (columns, values); their count.
  static int nonzeros(const double* a, int n, Eigen::Index inc, int* cols, double* vals) {
    int ne = 0;
    for (int c = 0; c < n; ++c)
      if (a[c * inc] != 0) {
        cols[ne] = c;
        vals[ne++] = a[c * inc];
      }
    return ne;
  }

  // Jacobian rows J (rows x (nx + nu)) of a node quantity at node n of interval k, pulled
  // back onto (dx_0, dU): row r of pulled_ = [d/dx_0, d/dU] over the columns of x_0 and of
  // controls 0..k (the later ones do not reach the node: never read), pulledOffset_(r) = the
  // offset from e_k (to add to the value). With p = J_x S_n (the sum of the rows of S_n that
  // J_x has nonzeros for) a row is p_x [Mx_k Mu_k] + [0, p_u + J_u at interval k], the sum
  // over p_x's nonzeros only (residual rows of zero weight, constraints on a few states are
  // mostly zeros). A row whose state part is the negative of the previous such row's (the two
  // sides of a tightened input bound, method (7)) pulls back to the negative: its products
  // are not formed (negation commutes with rounding). Exact: the skipped terms are zeros, and
  // every sum runs in the order of the dense products. Also lists the nonzero rows for the
  // least squares; without zeroRows the rows of a zero J are left as they were (the least
  // squares read the listed rows only; the constraints read every row).
  void pullBack(int k, int n, const MatXX& J, int rows, bool zeroRows) {
    const int nx = d_.nx, nu = d_.nu, len = nx + k * nu;
    int t = 0, prev = -1, prevQ = 0, half = 0;
    double sign = 1;  // of jxS_ (the last row computed) in the previous state row
    for (int r = 0; r < rows; ++r) {
      double* out = pulled_.data() + static_cast<Eigen::Index>(r) * pulled_.cols();
      // This row's state entries, in the half of cols_/vals_ the previous state row's are not.
      int* cols = cols_.data() + half * nx;
      double* vals = vals_.data() + half * nx;
      const int q = nonzeros(J.data() + r, nx, J.outerStride(), cols, vals);
      bool ctrl = false;
      for (int i = 0; i < nu; ++i) ctrl = ctrl || J(r, nx + i) != 0;
      if (q > 0 || ctrl) lsRows_(t++) = r;
      if (q == 0) {
        pulledOffset_(r) = 0;
        if (!zeroRows && !ctrl) continue;
        std::fill(out, out + len, 0.0);
        for (int i = 0; i < nu; ++i) out[len + i] = J(r, nx + i);
        continue;
      }
      bool negated = prev >= 0 && q == prevQ;
      const int* pc = cols_.data() + (1 - half) * nx;
      const double* pv = vals_.data() + (1 - half) * nx;
      for (int e = 0; e < q && negated; ++e) negated = cols[e] == pc[e] && vals[e] == -pv[e];
      if (negated) {
        const double* po = pulled_.data() + static_cast<Eigen::Index>(prev) * pulled_.cols();
        for (int i = 0; i < len; ++i) out[i] = -po[i];
        sign = -sign;
        for (int i = 0; i < nu; ++i) out[len + i] = J(r, nx + i) + sign * jxS_(nx + i);
        pulledOffset_(r) = -pulledOffset_(prev);
      } else {
        // p = J_x S_n, then its state part times [Mx_k Mu_k] and e_k.
        simd::sparseRowProductFew(nx + nu, q, vals, cols, Sn_[n].data(), nx + nu, jxS_.data());
        const int m = nonzeros(jxS_.data(), nx, 1, pCols_.data(), pVals_.data());
        simd::sparseRowProductFew(len, m, pVals_.data(), pCols_.data(), T_[k].data(), ldT(), out);
        double off = 0;
        if (k > 0)
          for (int e = 0; e < m; ++e) off += pVals_[e] * e_[k](pCols_[e]);
        pulledOffset_(r) = off;
        sign = 1;
        for (int i = 0; i < nu; ++i) out[len + i] = J(r, nx + i) + jxS_(nx + i);
      }
      prev = r;
      prevQ = q;
      half = 1 - half;
    }
    nLs_ = t;
  }
  void pullBackTerminal(const MatXX& J, int rows) {
    nLs_ = 0;
    for (int r = 0; r < rows; ++r) {
      double* out = pulled_.data() + static_cast<Eigen::Index>(r) * pulled_.cols();
      const int q = nonzeros(J.data() + r, d_.nx, J.outerStride(), cols_.data(), vals_.data());
      simd::sparseRowProductFew(d_.nx + nU_, q, vals_.data(), cols_.data(), T_[d_.N].data(), ldT(),
                                out);
      double off = 0;
      for (int e = 0; e < q; ++e) off += vals_[e] * e_[d_.N](cols_[e]);
      pulledOffset_(r) = off;
      if (q > 0) lsRows_(nLs_++) = r;
    }
  }
  // 1/2 w |r + cst + JU dU + Jx0 dx0|^2 over the rows pullBack listed (the others have zero
  // Jacobians) and the first c columns of dU (the later controls do not reach the node).
  // The rank-t update is written out: Eigen's blocked one costs more than the sums on these
  // small blocks, and a zero entry of JU skips its column.
  void accumulateLeastSquares(const VecX& r, int rows, double w, int c) {
    pulledOffset_.head(rows) += r.head(rows);
    const int t = nLs_, nx = d_.nx;
    const Eigen::Index ld = pulled_.cols();
    double* H = qp_.H.data();
    const Eigen::Index ldH = qp_.H.outerStride(), ldG = Gx_.outerStride();
    for (int b = 0; b < c; ++b) {
      double* Hb = H + b * ldH;
      for (int i = 0; i < t; ++i) {
        const double* U = pulled_.data() + lsRows_(i) * ld + nx;
        const double s = w * U[b];
        if (s != 0) simd::axpy(b + 1, s, U, Hb);
      }
    }
    for (int i = 0; i < t; ++i) {
      const int row = lsRows_(i);
      const double* X0 = pulled_.data() + row * ld;
      const double* U = X0 + nx;
      const double s = w * pulledOffset_(row);
      if (s != 0) simd::axpy(c, s, U, g0_.data());
      for (int j = 0; j < nx; ++j) {
        const double sj = w * X0[j];
        if (sj == 0) continue;
        simd::axpy(c, sj, U, Gx_.data() + j * ldG);
      }
    }
  }
  // w (g^T dz + 1/2 dz^T H dz) with dz = d(x_ks, u_k) expressed in (dx0, dU).
  void accumulateSmooth(int k, int n, const NodeEval& e, double w) {
    const int nx = d_.nx, nu = d_.nu;
    if (!e.hasHessian) {
      bool stateZero = true, controlZero = true;
      for (int i = 0; i < nx; ++i) stateZero = stateZero && e.g(i) == 0.0;
      for (int i = 0; i < nu; ++i) controlZero = controlZero && e.g(nx + i) == 0.0;
      if (stateZero && controlZero) return;
      if (stateZero) {
        // A gradient of the controls alone (the CE's slack cost): S_n^T g_x and its pull-back
        // are zeros, which add nothing (up to the sign of a zero sum).
        g0_.segment(k * nu, nu) += w * e.g.tail(nu);
        return;
      }
      // A gradient alone: g0 += w JUz^T g through S_n^T g_x, two matrix-vector products
      // instead of the products that form JUz and Jx0z (docs/performance.md).
      smoothGrad_.noalias() = Sn_[n].transpose() * e.g.head(nx);
      if (k > 0)
        g0_.head(k * nu).noalias() +=
            w * (Mu(k).leftCols(k * nu).transpose() * smoothGrad_.head(nx));
      g0_.segment(k * nu, nu) += w * (smoothGrad_.tail(nu) + e.g.tail(nu));
      return;
    }
    // Rows of dz: the state part is S_n [dx_k; du_k], the control part du_k.
    smoothU_.topRows(nx).setZero();
    if (k > 0)
      assignProduct(smoothU_.topRows(nx).leftCols(k * nu), Sn_[n].leftCols(nx),
                    Mu(k).leftCols(k * nu));
    smoothU_.topRows(nx).middleCols(k * nu, nu) = Sn_[n].rightCols(nu);
    smoothU_.bottomRows(nu).setZero();
    smoothU_.bottomRows(nu).middleCols(k * nu, nu).setIdentity();
    assignProduct(smoothX0_.topRows(nx), Sn_[n].leftCols(nx), Mx(k));
    smoothX0_.bottomRows(nu).setZero();
    smoothOffset_.head(nx).noalias() = Sn_[n].leftCols(nx) * e_[k];
    smoothOffset_.tail(nu).setZero();
    g0_.noalias() += w * (smoothU_.transpose() * e.g);
    if (e.hasHessian) {
      // Hessian terms: H += w JU^T Hc JU, g0 += w JU^T Hc cz, Gx += w JU^T Hc Jx0.
      smoothHOffset_ = e.H * smoothOffset_;
      g0_.noalias() += w * (smoothU_.transpose() * smoothHOffset_);
      smoothHU_.noalias() = e.H * smoothU_;
      qp_.H.noalias() += w * (smoothU_.transpose() * smoothHU_);
      smoothHX0_.noalias() = e.H * smoothX0_;
      Gx_.noalias() += w * (smoothU_.transpose() * smoothHX0_);
    }
  }
  // The terminal smooth term must be linear in x_N (its Hessian is not read).
  void accumulateSmoothTerminal(const NodeEval& e) {
    const int nx = d_.nx;
    if (e.g.head(nx).cwiseAbs().maxCoeff() == 0.0) return;
    g0_.noalias() += Mu(d_.N).transpose() * e.g.head(nx);
  }
  // The rows' first c columns of dU (the others stay the zeros of DenseQp's construction).
  void storeConstraints(const NodeEval& e, int rows, int row, int c) {
    const int nx = d_.nx;
    for (int r = 0; r < rows; ++r) {
      const double* src = pulled_.data() + static_cast<Eigen::Index>(r) * pulled_.cols();
      for (int j = 0; j < nx; ++j) Cx_(row + r, j) = src[j];
      for (int j = 0; j < c; ++j) qp_.A(row + r, j) = src[nx + j];
      // lo <= h + cst + J dU + Jx0 dx0 <= hi
      b0lo_(row + r) = e.hlo(r) - e.h(r) - pulledOffset_(r);
      b0hi_(row + r) = e.hhi(r) - e.h(r) - pulledOffset_(r);
    }
  }

  // Applies the QP step. Multiple-shooting mode: linearised node update. Rollout mode:
  // nodes re-integrated from the embedded x_0; halve the step while the rollout fails.
  RtiStatus takeStep() {
    const int N = d_.N, nu = d_.nu;
    const VecX& dU = sol_.x;
    if (!opt_.rolloutNodes) {
      for (int k = 0; k <= N; ++k) {
        x_[k] += e_[k];
        // x_k += Mx_k dx_0, then += Mu_k dU, each row's sum in column order (as the
        // column-major product did). Mu_k's columns of controls k.. are zeros: a sum from +0
        // that skips zero terms is the same number (it is never -0, and s + 0 = s).
        for (int i = 0; i < d_.nx; ++i) {
          const double* t = T_[k].data() + static_cast<Eigen::Index>(i) * ldT();
          double sx = 0, su = 0;
          for (int j = 0; j < d_.nx; ++j) sx += t[j] * dx0_(j);
          x_[k](i) += sx;
          for (int j = 0, c = k * nu; j < c; ++j) su += t[d_.nx + j] * dU(j);
          x_[k](i) += su;
        }
      }
      for (int k = 0; k < N; ++k) u_[k] += dU.segment(k * nu, nu);
      info_.stepLength = 1.0;
      info_.stepNorm = dU.cwiseAbs().maxCoeff();
      return RtiStatus::Ok;
    }
    for (int k = 0; k < N; ++k) uOld_[k] = u_[k];
    for (int k = 0; k <= N; ++k) xOld_[k] = x_[k];
    // The merit at the current point is taken with the measurement already embedded:
    // re-evaluate it when x_0 moved (the linearisation point is the previous prediction).
    double sigma = opt_.meritSigma;
    if (opt_.meritLineSearch) {
      sigma = std::max(sigma, 2.0 * sol_.yConstr.cwiseAbs().maxCoeff());
      x_[0] = x0new_;
      double c0 = 0, v0 = 0;
      merit0_ = rollout(&c0, &v0) ? c0 + sigma * v0 : INFINITY;
    }
    double alpha = 1.0;
    for (int t = 0; t <= opt_.maxStepHalvings; ++t, alpha *= 0.5) {
      for (int k = 0; k < N; ++k) u_[k] = uOld_[k] + alpha * dU.segment(k * nu, nu);
      x_[0] = x0new_;
      double c = 0, v = 0;
      if (!rollout(opt_.meritLineSearch ? &c : nullptr, &v)) continue;
      if (opt_.meritLineSearch && !(c + sigma * v <= merit0_ + 1e-12 * std::abs(merit0_))) continue;
      info_.stepLength = alpha;
      info_.stepNorm = alpha * dU.cwiseAbs().maxCoeff();
      return RtiStatus::Ok;
    }
    for (int k = 0; k < N; ++k) u_[k] = uOld_[k];
    for (int k = 0; k <= N; ++k) x_[k] = xOld_[k];
    return RtiStatus::StepRejected;
  }

  // Damped BFGS (Powell): B+ = B - B s s^T B / s^T B s + y y^T / s^T y with y blended toward
  // B s so that s^T y >= 0.2 s^T B s; B starts as the Gauss-Newton Hessian. Writes qp_.H.
  void updateBfgs() {
    if (!haveB_) {
      B_ = qp_.H;  // upper triangle is what counts
      haveB_ = true;
    } else if (havePair_) {
      gLnew_ = g0_;
      gLnew_.noalias() += qp_.A.transpose() * yC_;
      yB_ = gLnew_ - gLold_;
      Bs_.noalias() = B_.template selfadjointView<Eigen::Upper>() * sB_;
      const double sBs = sB_.dot(Bs_), sy = sB_.dot(yB_);
      if (sBs > 1e-300) {
        const double theta = sy >= 0.2 * sBs ? 1.0 : 0.8 * sBs / (sBs - sy);
        yB_ = theta * yB_ + (1.0 - theta) * Bs_;
        const double syd = sB_.dot(yB_);
        B_.template selfadjointView<Eigen::Upper>().rankUpdate(Bs_, -1.0 / sBs);
        B_.template selfadjointView<Eigen::Upper>().rankUpdate(yB_, 1.0 / syd);
      }
      havePair_ = false;
    }
    qp_.H = B_;
  }

  static double violation(const NodeEval& e, int rows) {
    double v = 0;
    for (int i = 0; i < rows; ++i)
      v += std::max(0.0, e.h(i) - e.hhi(i)) + std::max(0.0, e.hlo(i) - e.h(i));
    return v;
  }

  // x_{k+1} = RK4(x_k, u_k) from x_0; every node must be valid for the problem. With
  // cost != nullptr also evaluates the objective and the constraint violation (l1).
  bool rollout(double* cost = nullptr, double* viol = nullptr) {
    const auto dyn = dynamics();
    const double h = d_.h();
    double c = 0, v = 0;
    for (int k = 0; k < d_.N; ++k) {
      xr_ = x_[k];
      for (int s = 0; s <= d_.steps; ++s) {
        if (cost) {
          if (!p_.node(k, s, xr_, u_[k], node_, false)) return false;
          if (s < d_.steps) c += h * (0.5 * node_.r.squaredNorm() + node_.c);
          v += violation(node_, d_.nh);
        }
        if (s == d_.steps) break;
        if (!rk_.step(dyn, xr_, u_[k], h)) return false;
        if (!p_.stateValid(xr_)) return false;
      }
      x_[k + 1] = xr_;
      if (cost) {
        if (!p_.controlResidual(k, u_[k], ru_, Jru_)) return false;
        c += 0.5 * ru_.squaredNorm();
      }
    }
    if (cost) {
      if (!p_.terminal(x_[d_.N], term_, false)) return false;
      c += 0.5 * term_.r.squaredNorm() + term_.c;
      v += violation(term_, d_.nhT);
      *cost = c;
      if (viol) *viol = v;
    }
    return true;
  }

  const P& p_;
  OcpDims d_;
  RtiOptions opt_;
  int nU_, nc_;
  Rk4Sensitivity rk_;
  DenseQp qp_;
  QpSolution sol_;
  DenseQpSolver qpSolver_;
  RtiInfo info_;
  bool prepared_ = false;
  int iterations_ = 0;
  double merit0_ = 0;
  double radius_ = 0;
  // RtiOptions::hessian = Bfgs (updateBfgs()): the matrix B_ over dU, the last step sB_ and the
  // change yB_ of the condensed Lagrangian's gradient (gLold_ -> gLnew_, with the QP's
  // constraint multipliers yC_), Bs_ = B_ sB_; havePair_: a step since the last update.
  bool haveB_ = false, havePair_ = false;
  MatXX B_;
  VecX gLold_, gLnew_, sB_, yB_, Bs_, yC_;

  // The linearisation point (nodes x_, controls u_), every integrator node xn_ with its
  // sensitivity Sn_ = d xn / d(x_k, u_k), the gaps, and the saved point of a line search.
  std::vector<VecX> x_, u_, xn_, e_, gap_, uOld_, xOld_;
  using RowMat = Rk4Sensitivity::RowMat;
  std::vector<RowMat> Sn_;  ///< row-major like the integrator's stages (no copy per step)
  // Condensing: dx_k = Mx_k dx_0 + Mu_k dU + e_k, T_k = [Mx_k Mu_k] row-major (its rows are
  // what the pull-backs sum).
  std::vector<RowMat> T_;
  NodeEval node_, term_;
  // The QP's dx_0 terms: g = g0_ + Gx_ dx_0, bounds b0lo_/b0hi_ - Cx_ dx_0.
  MatXX Gx_, Cx_;
  VecX g0_, b0lo_, b0hi_;
  // One node's rows pulled back onto (dx_0, dU): pulled_ = [d/dx_0, d/dU] (row-major),
  // pulledOffset_ = the part from e_k; jxS_ = one row's J_x S_n.
  RowMat pulled_;
  VecX pulledOffset_, jxS_;
  // A smooth cost term's rows dz = (dx, du) of a node in (dx_0, dU), and H times them.
  MatXX smoothU_, smoothX0_, smoothHU_, smoothHX0_;
  VecX smoothOffset_, smoothHOffset_, smoothGrad_;
  VecX ru_, dx0_, x0new_, xr_;
  // The nonzeros of a row of J (or of A) and of p_'s state part; the rows with a nonzero
  // Jacobian for the least squares.
  std::vector<int> cols_, pCols_;
  std::vector<double> vals_, pVals_;
  Eigen::ArrayXi lsRows_;
  int nLs_ = 0;
  MatXX Jru_;
};

}  // namespace tubempc
