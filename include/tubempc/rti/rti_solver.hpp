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
    Mx_.assign(d_.N + 1, MatXX::Zero(nx, nx));
    Mu_.assign(d_.N + 1, MatXX::Zero(nx, nU_));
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
    pulledState_ = MatXX::Zero(rows, nx);
    pulledU_ = MatXX::Zero(rows, nU_);
    pulledX0_ = MatXX::Zero(rows, nx);
    pulledOffset_ = VecX::Zero(rows);
    stateRowIdx_ = Eigen::ArrayXi::Zero(rows);
    stateColIdx_ = Eigen::ArrayXi::Zero(nx);
    compactJ_ = MatXX::Zero(rows, nx);
    compactS_ = MatXX::Zero(nx, nx + nu);
    compactU_ = MatXX::Zero(rows, nU_);
    compactX0_ = MatXX::Zero(rows, nx);
    compactOffset_ = VecX::Zero(rows);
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
    mirror_ = Eigen::ArrayXi::Zero(rows);
    lsRowsUT_ = MatXX::Zero(nU_, rows);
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
      xn_[b] = x_[k];
      Sn_[b].setZero();
      Sn_[b].leftCols(nx).setIdentity();
      for (int s = 0; s < S; ++s) {
        xn_[b + s + 1] = xn_[b + s];
        Sn_[b + s + 1] = Sn_[b + s];
        if (!rk_.step(dyn, xn_[b + s + 1], Sn_[b + s + 1], u_[k], h))
          return fail(RtiStatus::IntegrationFailed);
      }
      gap_[k] = xn_[b + S] - x_[k + 1];
    }
    info_.tIntegrate = sw.us();

    // 2. Condensing of the state sensitivities: dx_k = Mx_k dx_0 + Mu_k dU + e_k.
    sw.restart();
    Mx_[0].setIdentity();
    Mu_[0].setZero();
    e_[0].setZero();
    for (int k = 0; k < N; ++k) {
      const auto A = Sn_[k * (S + 1) + S].leftCols(nx);
      const auto B = Sn_[k * (S + 1) + S].rightCols(nu);
      if (k == 0)
        Mx_[1] = A;  // A Mx_0 with Mx_0 = I
      else
        assignProduct(Mx_[k + 1], A, Mx_[k]);
      // Only the columns of earlier controls are nonzero in Mu_k.
      Mu_[k + 1].setZero();
      if (k > 0) assignProduct(Mu_[k + 1].leftCols(k * nu), A, Mu_[k].leftCols(k * nu));
      Mu_[k + 1].middleCols(k * nu, nu) = B;
      e_[k + 1].noalias() = A * e_[k];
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
            pullBack(k, n, node_.Jr, d_.nr);
            accumulateLeastSquares(node_.r, d_.nr, h, (k + 1) * nu);
          }
          accumulateSmooth(k, n, node_, h);
          cost += h * (0.5 * node_.r.squaredNorm() + node_.c);
        }
        if (d_.nh > 0) {
          info_.violation += violation(node_, d_.nh);
          pullBack(k, n, node_.Jh, d_.nh);
          storeConstraints(node_, d_.nh, row);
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
      storeConstraints(term_, d_.nhT, row);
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

  // Jacobian rows J (rows x (nx + nu)) of a node quantity at node n of interval k, pulled
  // back: pulledU_ = d/dU, pulledX0_ = d/dx_0, pulledOffset_ = the offset from e_k (to add to the
  // value). Only the m rows of J with a nonzero state part and the q state columns they touch enter
  // the products (residual rows of zero weight, constraints on a few states); the other rows
  // pull back to zero apart from their control part. A row whose state part is the negative
  // of the previous such row's (the two sides of a tightened input bound, method (7)) pulls
  // back to the negative: its products are not formed (negation commutes with rounding).
  // Exact: the skipped terms are zeros. Also lists the nonzero rows for the least squares.
  void pullBack(int k, int n, const MatXX& J, int rows) {
    const int nx = d_.nx, nu = d_.nu;
    int m = 0, q = 0, t = 0;
    for (int r = 0; r < rows; ++r) {
      const bool state = (J.row(r).head(nx).array() != 0).any();
      if (state) stateRowIdx_(m++) = r;
      if (state || (J.row(r).tail(nu).array() != 0).any()) lsRows_(t++) = r;
    }
    nLs_ = t;
    for (int c = 0; c < nx; ++c)
      if ((J.col(c).head(rows).array() != 0).any()) stateColIdx_(q++) = c;
    auto JU = pulledU_.topRows(rows);
    JU.setZero();
    JU.middleCols(k * nu, nu) = J.topRows(rows).rightCols(nu);
    pulledX0_.topRows(rows).setZero();
    pulledOffset_.head(rows).setZero();
    if (m == 0) return;
    const auto ci = stateColIdx_.head(q);
    // Distinct state parts (up to sign): mirror_(i) = +-(1 + the distinct row of row i).
    int nd = 0;
    for (int i = 0; i < m; ++i) {
      const int r = stateRowIdx_(i);
      if (i > 0) {
        const int rp = stateRowIdx_(i - 1);
        bool negated = true;
        for (int j = 0; j < q && negated; ++j) negated = J(r, ci(j)) == -J(rp, ci(j));
        if (negated) {
          mirror_(i) = -mirror_(i - 1);
          continue;
        }
      }
      compactJ_.row(nd).head(q) = J(r, ci);
      mirror_(i) = ++nd;
    }
    auto Jc = compactJ_.topLeftCorner(nd, q);
    auto Sc = compactS_.topRows(q);
    Sc = Sn_[n](ci, Eigen::all);
    auto Pk = pulledState_.topRows(nd);
    assignProduct(Pk, Jc, Sc.leftCols(nx));
    auto JUc = compactU_.topRows(nd);
    if (k > 0) assignProduct(JUc.leftCols(k * nu), Pk, Mu_[k].leftCols(k * nu));
    assignProduct(JUc.middleCols(k * nu, nu), Jc, Sc.rightCols(nu));
    if (k == 0) {
      compactX0_.topRows(nd) = Pk;  // Mx_0 = I, e_0 = 0
      compactOffset_.head(nd).setZero();
    } else {
      assignProduct(compactX0_.topRows(nd), Pk, Mx_[k]);
      compactOffset_.head(nd).noalias() = Pk * e_[k];
    }
    for (int i = 0; i < m; ++i) {
      const int r = stateRowIdx_(i), j = std::abs(mirror_(i)) - 1;
      const double sign = mirror_(i) > 0 ? 1.0 : -1.0;
      if (k > 0) JU.row(r).head(k * nu) = sign * JUc.row(j).head(k * nu);
      JU.row(r).segment(k * nu, nu) += sign * JUc.row(j).segment(k * nu, nu);
      pulledX0_.row(r) = sign * compactX0_.row(j);
      pulledOffset_(r) = sign * compactOffset_(j);
    }
  }
  void pullBackTerminal(const MatXX& J, int rows) {
    const int nx = d_.nx;
    assignProduct(pulledU_.topRows(rows), J.leftCols(nx), Mu_[d_.N]);
    assignProduct(pulledX0_.topRows(rows), J.leftCols(nx), Mx_[d_.N]);
    pulledOffset_.head(rows).noalias() = J.leftCols(nx) * e_[d_.N];
    nLs_ = 0;
    for (int r = 0; r < rows; ++r)
      if ((J.row(r).head(nx).array() != 0).any()) lsRows_(nLs_++) = r;
  }
  // 1/2 w |r + cst + JU dU + Jx0 dx0|^2 over the rows pullBack listed (the others have zero
  // Jacobians) and the first c columns of dU (the later controls do not reach the node).
  // The rank-t update is written out: Eigen's blocked one costs more than the sums on these
  // small blocks, and a zero entry of JU skips its column.
  void accumulateLeastSquares(const VecX& r, int rows, double w, int c) {
    pulledOffset_.head(rows) += r.head(rows);
    const int t = nLs_, nx = d_.nx;
    for (int i = 0; i < t; ++i)
      lsRowsUT_.col(i).head(c) = pulledU_.row(lsRows_(i)).head(c).transpose();
    for (int b = 0; b < c; ++b)
      for (int i = 0; i < t; ++i) {
        const double s = w * lsRowsUT_(b, i);
        if (s != 0) qp_.H.col(b).head(b + 1) += s * lsRowsUT_.col(i).head(b + 1);
      }
    for (int i = 0; i < t; ++i) {
      const int row = lsRows_(i);
      const double s = w * pulledOffset_(row);
      if (s != 0) g0_.head(c) += s * lsRowsUT_.col(i).head(c);
      for (int j = 0; j < nx; ++j) {
        const double sj = w * pulledX0_(row, j);
        if (sj != 0) Gx_.col(j).head(c) += sj * lsRowsUT_.col(i).head(c);
      }
    }
  }
  // w (g^T dz + 1/2 dz^T H dz) with dz = d(x_ks, u_k) expressed in (dx0, dU).
  void accumulateSmooth(int k, int n, const NodeEval& e, double w) {
    const int nx = d_.nx, nu = d_.nu;
    if (e.g.cwiseAbs().maxCoeff() == 0.0 && !e.hasHessian) return;
    if (!e.hasHessian) {
      // A gradient alone: g0 += w JUz^T g through S_n^T g_x, two matrix-vector products
      // instead of the products that form JUz and Jx0z (docs/performance.md).
      smoothGrad_.noalias() = Sn_[n].transpose() * e.g.head(nx);
      if (k > 0)
        g0_.head(k * nu).noalias() +=
            w * (Mu_[k].leftCols(k * nu).transpose() * smoothGrad_.head(nx));
      g0_.segment(k * nu, nu) += w * (smoothGrad_.tail(nu) + e.g.tail(nu));
      return;
    }
    // Rows of dz: the state part is S_n [dx_k; du_k], the control part du_k.
    smoothU_.topRows(nx).setZero();
    if (k > 0)
      assignProduct(smoothU_.topRows(nx).leftCols(k * nu), Sn_[n].leftCols(nx),
                    Mu_[k].leftCols(k * nu));
    smoothU_.topRows(nx).middleCols(k * nu, nu) = Sn_[n].rightCols(nu);
    smoothU_.bottomRows(nu).setZero();
    smoothU_.bottomRows(nu).middleCols(k * nu, nu).setIdentity();
    assignProduct(smoothX0_.topRows(nx), Sn_[n].leftCols(nx), Mx_[k]);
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
    g0_.noalias() += Mu_[d_.N].transpose() * e.g.head(nx);
  }
  void storeConstraints(const NodeEval& e, int rows, int row) {
    qp_.A.middleRows(row, rows) = pulledU_.topRows(rows);
    Cx_.middleRows(row, rows) = pulledX0_.topRows(rows);
    // lo <= h + cst + J dU + Jx0 dx0 <= hi
    b0lo_.segment(row, rows) = e.hlo.head(rows) - e.h.head(rows) - pulledOffset_.head(rows);
    b0hi_.segment(row, rows) = e.hhi.head(rows) - e.h.head(rows) - pulledOffset_.head(rows);
  }

  // Applies the QP step. Multiple-shooting mode: linearised node update. Rollout mode:
  // nodes re-integrated from the embedded x_0; halve the step while the rollout fails.
  RtiStatus takeStep() {
    const int N = d_.N, nu = d_.nu;
    const VecX& dU = sol_.x;
    if (!opt_.rolloutNodes) {
      for (int k = 0; k <= N; ++k) {
        x_[k] += e_[k];
        x_[k].noalias() += Mx_[k] * dx0_;
        x_[k].noalias() += Mu_[k] * dU;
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
  bool haveB_ = false, havePair_ = false;
  MatXX B_;
  VecX gLold_, gLnew_, sB_, yB_, Bs_, yC_;

  // The linearisation point (nodes x_, controls u_), every integrator node xn_ with its
  // sensitivity Sn_ = d xn / d(x_k, u_k), the gaps, and the saved point of a line search.
  std::vector<VecX> x_, u_, xn_, e_, gap_, uOld_, xOld_;
  using RowMat = Rk4Sensitivity::RowMat;
  std::vector<RowMat> Sn_;  ///< row-major like the integrator's stages (no copy per step)
  // Condensing: dx_k = Mx_k dx_0 + Mu_k dU + e_k.
  std::vector<MatXX> Mx_, Mu_;
  NodeEval node_, term_;
  // The QP's dx_0 terms: g = g0_ + Gx_ dx_0, bounds b0lo_/b0hi_ - Cx_ dx_0.
  MatXX Gx_, Cx_;
  VecX g0_, b0lo_, b0hi_;
  // One node's rows pulled back onto (dx_0, dU): pulledU_ = d/dU, pulledX0_ = d/dx_0,
  // pulledOffset_ = the part from e_k; pulledState_ = J_x S_x (the rows through x_k).
  MatXX pulledState_, pulledU_, pulledX0_;
  VecX pulledOffset_;
  // A smooth cost term's rows dz = (dx, du) of a node in (dx_0, dU), and H times them.
  MatXX smoothU_, smoothX0_, smoothHU_, smoothHX0_;
  VecX smoothOffset_, smoothHOffset_, smoothGrad_;
  VecX ru_, dx0_, x0new_, xr_;
  // pullBack's compaction: nonzero rows and state columns of J, and the compact products;
  // the rows of distinct state parts (mirror_), and the nonzero rows for the least squares.
  Eigen::ArrayXi stateRowIdx_, stateColIdx_, mirror_, lsRows_;
  int nLs_ = 0;
  MatXX lsRowsUT_;  ///< the least squares' rows of JU, transposed
  MatXX compactJ_, compactS_, compactU_, compactX0_;
  VecX compactOffset_;
  MatXX Jru_;
};

}  // namespace tubempc
