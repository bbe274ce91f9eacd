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
#include "tubempc/rti/rti_memory.hpp"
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
        dims_(d_),
        opt_(opt),
        rk_(d_.nx, d_.nu),
        qp_(dims_.nU, dims_.nc),
        sol_(dims_.nU, dims_.nc),
        qpSolver_(dims_.nU, dims_.nc, opt.qp),
        mem_(dims_, opt.trustRadius),
        ws_(dims_) {
    const int nx = d_.nx, nu = d_.nu;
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
    for (int k = 0; k <= d_.N; ++k) mem_.nodes[k] = x[k];
    for (int k = 0; k < d_.N; ++k) mem_.controls[k] = u[k];
    prepared_ = false;
  }
  /// Sets the controls and rolls the nodes out from embed(xm). False if the rollout fails.
  bool setControls(const VecX& xm, const std::vector<VecX>& u) {
    for (int k = 0; k < d_.N; ++k) mem_.controls[k] = u[k];
    p_.embed(xm, mem_.nodes[0]);
    prepared_ = false;
    return rollout();
  }
  const std::vector<VecX>& nodes() const { return mem_.nodes; }
  const std::vector<VecX>& controls() const { return mem_.controls; }
  /// State at node s of interval k of the last preparation (s = 0..steps).
  const VecX& nodeState(int k, int s) const { return ws_.gridStates[k * (d_.steps + 1) + s]; }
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
      ws_.gridStates[b] = mem_.nodes[k];  // its sensitivity is [I 0] for good (the constructor's)
      for (int s = 0; s < S; ++s)
        if (!rk_.step(dyn, ws_.gridStates[b + s], ws_.gridSensitivities[b + s],
                      ws_.gridStates[b + s + 1], ws_.gridSensitivities[b + s + 1], mem_.controls[k],
                      h))
          return fail(RtiStatus::IntegrationFailed);
      ws_.gaps[k] = ws_.gridStates[b + S] - mem_.nodes[k + 1];
    }
    info_.tIntegrate = sw.us();

    // 2. Condensing of the state sensitivities: dx_k = Mx_k dx_0 + Mu_k dU + e_k.
    sw.restart();
    // Row r of T_k+1 = [A Mx_k, A Mu_k + B at interval k] sums the rows of T_k that A's row
    // r has nonzeros for, over the columns of x_0 and the earlier controls (docs/solver.md,
    // "Condensing"); the products' sums in the dense products' order, zero terms skipped.
    ws_.offsets[0].setZero();
    for (int k = 0; k < N; ++k) {
      const RowMat& Sk = ws_.gridSensitivities[k * (S + 1) + S];
      const int len = nx + k * nu;
      for (int r = 0; r < nx; ++r) {
        double* out = ws_.condensed[k + 1].data() + static_cast<Eigen::Index>(r) * ldT();
        const double* a = Sk.data() + static_cast<Eigen::Index>(r) * Sk.cols();
        if (k == 0) {
          std::copy(a, a + nx, out);  // A Mx_0 with Mx_0 = I
        } else {
          const int ne = nonzeros(a, nx, 1, ws_.rowColumns.data(), ws_.rowValues.data());
          simd::sparseRowProductFew(len, ne, ws_.rowValues.data(), ws_.rowColumns.data(),
                                    ws_.condensed[k].data(), ldT(), out);
        }
        std::copy(a + nx, a + nx + nu, out + len);  // B
      }
      ws_.offsets[k + 1].noalias() = Sk.leftCols(nx) * ws_.offsets[k];
      ws_.offsets[k + 1] += ws_.gaps[k];
    }

    // 3. Costs and constraints at every node, pulled back onto (dx_0, dU).
    qp_.H.setZero();
    ws_.gradient0.setZero();
    ws_.gradientX0.setZero();
    double cost = 0;
    int row = 0;
    for (int k = 0; k < N; ++k) {
      for (int s = 0; s <= S; ++s) {
        const int n = k * (S + 1) + s;
        if (!p_.node(k, s, ws_.gridStates[n], mem_.controls[k], ws_.node, true))
          return fail(RtiStatus::EvaluationFailed);
        // Cost on s < S (rectangle rule per interval), constraints on every node.
        if (s < S) {
          if (d_.nr > 0) {
            pullBack(k, n, ws_.node.Jr, d_.nr, false);
            accumulateLeastSquares(ws_.node.r, d_.nr, h, (k + 1) * nu);
          }
          accumulateSmooth(k, n, ws_.node, h);
          cost += h * (0.5 * ws_.node.r.squaredNorm() + ws_.node.c);
        }
        if (d_.nh > 0) {
          info_.violation += violation(ws_.node, d_.nh);
          pullBack(k, n, ws_.node.Jh, d_.nh, true);
          storeConstraints(ws_.node, d_.nh, row, (k + 1) * nu);
          row += d_.nh;
        }
      }
      // Control residuals.
      if (d_.nru > 0) {
        if (!p_.controlResidual(k, mem_.controls[k], ws_.controlResidual, ws_.controlJacobian))
          return fail(RtiStatus::EvaluationFailed);
        qp_.H.block(k * nu, k * nu, nu, nu).noalias() +=
            ws_.controlJacobian.transpose() * ws_.controlJacobian;
        ws_.gradient0.segment(k * nu, nu).noalias() +=
            ws_.controlJacobian.transpose() * ws_.controlResidual;
        cost += 0.5 * ws_.controlResidual.squaredNorm();
      }
    }
    // Terminal node.
    if (!p_.terminal(mem_.nodes[N], ws_.terminal, true)) return fail(RtiStatus::EvaluationFailed);
    if (d_.nrT > 0) {
      pullBackTerminal(ws_.terminal.Jr, d_.nrT);
      accumulateLeastSquares(ws_.terminal.r, d_.nrT, 1.0, dims_.nU);
      cost += 0.5 * ws_.terminal.r.squaredNorm();
    }
    cost += ws_.terminal.c;
    accumulateSmoothTerminal(ws_.terminal);
    if (d_.nhT > 0) {
      info_.violation += violation(ws_.terminal, d_.nhT);
      pullBackTerminal(ws_.terminal.Jh, d_.nhT);
      storeConstraints(ws_.terminal, d_.nhT, row, dims_.nU);
      row += d_.nhT;
    }
    // Levenberg-Marquardt (only the upper part of H is read by the QP).
    qp_.H.diagonal().array() += opt_.levenbergMarquardt;
    if (opt_.hessian == HessianKind::Bfgs) updateBfgs();
    for (int k = 0; k < N; ++k) {
      qp_.lb.segment(k * nu, nu) = p_.ulo(k) - mem_.controls[k];
      qp_.ub.segment(k * nu, nu) = p_.uhi(k) - mem_.controls[k];
      if (opt_.trustRadius > 0) {
        for (int i = 0; i < nu; ++i) {
          const double span = p_.uhi(k)(i) - p_.ulo(k)(i);
          if (!std::isfinite(span) || span <= 0) continue;
          const double r = mem_.trustRadius * span;
          qp_.lb(k * nu + i) = std::max(qp_.lb(k * nu + i), -r);
          qp_.ub(k * nu + i) = std::min(qp_.ub(k * nu + i), r);
        }
      }
      // A problem may limit the step of strongly nonlinear controls (a trust region).
      if constexpr (requires(VecX & v) { p_.limitStep(0, mem_.controls[0], v, v); })
        p_.limitStep(k, mem_.controls[k], qp_.lb.segment(k * nu, nu), qp_.ub.segment(k * nu, nu));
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
    p_.embed(xm, ws_.embedded);
    ws_.dx0 = ws_.embedded - mem_.nodes[0];
    qp_.g = ws_.gradient0;
    qp_.g.noalias() += ws_.gradientX0 * ws_.dx0;
    if (dims_.nc > 0) {
      qp_.lbA = ws_.lower0;
      qp_.lbA.noalias() -= ws_.constraintX0 * ws_.dx0;
      qp_.ubA = ws_.upper0;
      qp_.ubA.noalias() -= ws_.constraintX0 * ws_.dx0;
    }
    Stopwatch sw;
    QpStatus qs = qpSolver_.solve(qp_, sol_);
    if (qs == QpStatus::Infeasible && opt_.relaxInfeasible && dims_.nc > 0) {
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
      mem_.trustRadius = st == RtiStatus::Ok && info_.stepLength == 1.0
                             ? std::min(2.0 * mem_.trustRadius, opt_.trustRadius)
                             : std::max(0.5 * mem_.trustRadius, opt_.trustRadiusMin);
    if (opt_.hessian == HessianKind::Bfgs && st == RtiStatus::Ok) {
      // Lagrangian gradient at the old point with the new multipliers, and the step.
      mem_.bfgs.multipliers = sol_.yConstr;
      mem_.bfgs.gradientOld = ws_.gradient0;
      mem_.bfgs.gradientOld.noalias() += qp_.A.transpose() * mem_.bfgs.multipliers;
      mem_.bfgs.step = info_.stepLength * sol_.x;
      mem_.bfgs.havePair = true;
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
    for (int k = 0; k + 1 < N; ++k) mem_.controls[k] = mem_.controls[k + 1];
    for (int k = 0; k < N; ++k) mem_.nodes[k] = mem_.nodes[k + 1];
    const auto dyn = dynamics();
    for (int s = 0; s < d_.steps; ++s)
      if (!rk_.step(dyn, mem_.nodes[N], mem_.controls[N - 1], d_.h()))
        return RtiStatus::IntegrationFailed;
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
      if (st == RtiStatus::StepRejected && opt_.trustRadius > 0 &&
          mem_.trustRadius > opt_.trustRadiusMin)
        continue;
      if (st != RtiStatus::Ok) return st;
      ++iterations_;
      double gap = 0;
      for (const auto& g : ws_.gaps) gap = std::max(gap, g.cwiseAbs().maxCoeff());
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
  Eigen::Index ldT() const { return dims_.ldCondensed(); }
  auto Mx(int k) const { return ws_.condensed[k].leftCols(d_.nx); }
  auto Mu(int k) const { return ws_.condensed[k].rightCols(dims_.nU); }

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
  // back onto (dx_0, dU): row r of `pulled` = [d/dx_0, d/dU] over the columns of x_0 and of
  // controls 0..k (the later ones do not reach the node: never read), pulledOffset(r) = the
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
    double sign = 1;  // of rowSensitivity (the last row computed) in the previous state row
    for (int r = 0; r < rows; ++r) {
      double* out = ws_.pulled.data() + static_cast<Eigen::Index>(r) * ws_.pulled.cols();
      // This row's state entries, in the half of rowColumns/rowValues the previous row's are not.
      int* cols = ws_.rowColumns.data() + half * nx;
      double* vals = ws_.rowValues.data() + half * nx;
      const int q = nonzeros(J.data() + r, nx, J.outerStride(), cols, vals);
      bool ctrl = false;
      for (int i = 0; i < nu; ++i) ctrl = ctrl || J(r, nx + i) != 0;
      if (q > 0 || ctrl) ws_.listedRows(t++) = r;
      if (q == 0) {
        ws_.pulledOffset(r) = 0;
        if (!zeroRows && !ctrl) continue;
        std::fill(out, out + len, 0.0);
        for (int i = 0; i < nu; ++i) out[len + i] = J(r, nx + i);
        continue;
      }
      bool negated = prev >= 0 && q == prevQ;
      const int* pc = ws_.rowColumns.data() + (1 - half) * nx;
      const double* pv = ws_.rowValues.data() + (1 - half) * nx;
      for (int e = 0; e < q && negated; ++e) negated = cols[e] == pc[e] && vals[e] == -pv[e];
      if (negated) {
        const double* po = ws_.pulled.data() + static_cast<Eigen::Index>(prev) * ws_.pulled.cols();
        for (int i = 0; i < len; ++i) out[i] = -po[i];
        sign = -sign;
        for (int i = 0; i < nu; ++i)
          out[len + i] = J(r, nx + i) + sign * ws_.rowSensitivity(nx + i);
        ws_.pulledOffset(r) = -ws_.pulledOffset(prev);
      } else {
        // p = J_x S_n, then its state part times [Mx_k Mu_k] and e_k.
        simd::sparseRowProductFew(nx + nu, q, vals, cols, ws_.gridSensitivities[n].data(), nx + nu,
                                  ws_.rowSensitivity.data());
        const int m = nonzeros(ws_.rowSensitivity.data(), nx, 1, ws_.stateColumns.data(),
                               ws_.stateValues.data());
        simd::sparseRowProductFew(len, m, ws_.stateValues.data(), ws_.stateColumns.data(),
                                  ws_.condensed[k].data(), ldT(), out);
        double off = 0;
        if (k > 0)
          for (int e = 0; e < m; ++e)
            off += ws_.stateValues[e] * ws_.offsets[k](ws_.stateColumns[e]);
        ws_.pulledOffset(r) = off;
        sign = 1;
        for (int i = 0; i < nu; ++i) out[len + i] = J(r, nx + i) + ws_.rowSensitivity(nx + i);
      }
      prev = r;
      prevQ = q;
      half = 1 - half;
    }
    ws_.leastSquaresRows = t;
  }
  void pullBackTerminal(const MatXX& J, int rows) {
    ws_.leastSquaresRows = 0;
    for (int r = 0; r < rows; ++r) {
      double* out = ws_.pulled.data() + static_cast<Eigen::Index>(r) * ws_.pulled.cols();
      const int q = nonzeros(J.data() + r, d_.nx, J.outerStride(), ws_.rowColumns.data(),
                             ws_.rowValues.data());
      simd::sparseRowProductFew(d_.nx + dims_.nU, q, ws_.rowValues.data(), ws_.rowColumns.data(),
                                ws_.condensed[d_.N].data(), ldT(), out);
      double off = 0;
      for (int e = 0; e < q; ++e) off += ws_.rowValues[e] * ws_.offsets[d_.N](ws_.rowColumns[e]);
      ws_.pulledOffset(r) = off;
      if (q > 0) ws_.listedRows(ws_.leastSquaresRows++) = r;
    }
  }
  // 1/2 w |r + cst + JU dU + Jx0 dx0|^2 over the rows pullBack listed (the others have zero
  // Jacobians) and the first c columns of dU (the later controls do not reach the node).
  // The rank-t update is written out: Eigen's blocked one costs more than the sums on these
  // small blocks, and a zero entry of JU skips its column.
  void accumulateLeastSquares(const VecX& r, int rows, double w, int c) {
    ws_.pulledOffset.head(rows) += r.head(rows);
    const int t = ws_.leastSquaresRows, nx = d_.nx;
    const Eigen::Index ld = ws_.pulled.cols();
    double* H = qp_.H.data();
    const Eigen::Index ldH = qp_.H.outerStride(), ldG = ws_.gradientX0.outerStride();
    for (int b = 0; b < c; ++b) {
      double* Hb = H + b * ldH;
      for (int i = 0; i < t; ++i) {
        const double* U = ws_.pulled.data() + ws_.listedRows(i) * ld + nx;
        const double s = w * U[b];
        if (s != 0) simd::axpy(b + 1, s, U, Hb);
      }
    }
    for (int i = 0; i < t; ++i) {
      const int row = ws_.listedRows(i);
      const double* X0 = ws_.pulled.data() + row * ld;
      const double* U = X0 + nx;
      const double s = w * ws_.pulledOffset(row);
      if (s != 0) simd::axpy(c, s, U, ws_.gradient0.data());
      for (int j = 0; j < nx; ++j) {
        const double sj = w * X0[j];
        if (sj == 0) continue;
        simd::axpy(c, sj, U, ws_.gradientX0.data() + j * ldG);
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
        ws_.gradient0.segment(k * nu, nu) += w * e.g.tail(nu);
        return;
      }
      // A gradient alone: g0 += w JUz^T g through S_n^T g_x, two matrix-vector products
      // instead of the products that form JUz and Jx0z (docs/performance.md).
      ws_.smoothGradient.noalias() = ws_.gridSensitivities[n].transpose() * e.g.head(nx);
      if (k > 0)
        ws_.gradient0.head(k * nu).noalias() +=
            w * (Mu(k).leftCols(k * nu).transpose() * ws_.smoothGradient.head(nx));
      ws_.gradient0.segment(k * nu, nu) += w * (ws_.smoothGradient.tail(nu) + e.g.tail(nu));
      return;
    }
    // Rows of dz: the state part is S_n [dx_k; du_k], the control part du_k.
    ws_.smoothU.topRows(nx).setZero();
    if (k > 0)
      assignProduct(ws_.smoothU.topRows(nx).leftCols(k * nu), ws_.gridSensitivities[n].leftCols(nx),
                    Mu(k).leftCols(k * nu));
    ws_.smoothU.topRows(nx).middleCols(k * nu, nu) = ws_.gridSensitivities[n].rightCols(nu);
    ws_.smoothU.bottomRows(nu).setZero();
    ws_.smoothU.bottomRows(nu).middleCols(k * nu, nu).setIdentity();
    assignProduct(ws_.smoothX0.topRows(nx), ws_.gridSensitivities[n].leftCols(nx), Mx(k));
    ws_.smoothX0.bottomRows(nu).setZero();
    ws_.smoothOffset.head(nx).noalias() = ws_.gridSensitivities[n].leftCols(nx) * ws_.offsets[k];
    ws_.smoothOffset.tail(nu).setZero();
    ws_.gradient0.noalias() += w * (ws_.smoothU.transpose() * e.g);
    if (e.hasHessian) {
      // Hessian terms: H += w JU^T Hc JU, g0 += w JU^T Hc cz, Gx += w JU^T Hc Jx0.
      ws_.smoothHOffset = e.H * ws_.smoothOffset;
      ws_.gradient0.noalias() += w * (ws_.smoothU.transpose() * ws_.smoothHOffset);
      ws_.smoothHU.noalias() = e.H * ws_.smoothU;
      qp_.H.noalias() += w * (ws_.smoothU.transpose() * ws_.smoothHU);
      ws_.smoothHX0.noalias() = e.H * ws_.smoothX0;
      ws_.gradientX0.noalias() += w * (ws_.smoothU.transpose() * ws_.smoothHX0);
    }
  }
  // The terminal smooth term must be linear in x_N (its Hessian is not read).
  void accumulateSmoothTerminal(const NodeEval& e) {
    const int nx = d_.nx;
    if (e.g.head(nx).cwiseAbs().maxCoeff() == 0.0) return;
    ws_.gradient0.noalias() += Mu(d_.N).transpose() * e.g.head(nx);
  }
  // The rows' first c columns of dU (the others stay the zeros of DenseQp's construction).
  void storeConstraints(const NodeEval& e, int rows, int row, int c) {
    const int nx = d_.nx;
    for (int r = 0; r < rows; ++r) {
      const double* src = ws_.pulled.data() + static_cast<Eigen::Index>(r) * ws_.pulled.cols();
      for (int j = 0; j < nx; ++j) ws_.constraintX0(row + r, j) = src[j];
      for (int j = 0; j < c; ++j) qp_.A(row + r, j) = src[nx + j];
      // lo <= h + cst + J dU + Jx0 dx0 <= hi
      ws_.lower0(row + r) = e.hlo(r) - e.h(r) - ws_.pulledOffset(r);
      ws_.upper0(row + r) = e.hhi(r) - e.h(r) - ws_.pulledOffset(r);
    }
  }

  // Applies the QP step. Multiple-shooting mode: linearised node update. Rollout mode:
  // nodes re-integrated from the embedded x_0; halve the step while the rollout fails.
  RtiStatus takeStep() {
    const int N = d_.N, nu = d_.nu;
    const VecX& dU = sol_.x;
    if (!opt_.rolloutNodes) {
      for (int k = 0; k <= N; ++k) {
        mem_.nodes[k] += ws_.offsets[k];
        // x_k += Mx_k dx_0, then += Mu_k dU, each row's sum in column order (as the
        // column-major product did). Mu_k's columns of controls k.. are zeros: a sum from +0
        // that skips zero terms is the same number (it is never -0, and s + 0 = s).
        for (int i = 0; i < d_.nx; ++i) {
          const double* t = ws_.condensed[k].data() + static_cast<Eigen::Index>(i) * ldT();
          double sx = 0, su = 0;
          for (int j = 0; j < d_.nx; ++j) sx += t[j] * ws_.dx0(j);
          mem_.nodes[k](i) += sx;
          for (int j = 0, c = k * nu; j < c; ++j) su += t[d_.nx + j] * dU(j);
          mem_.nodes[k](i) += su;
        }
      }
      for (int k = 0; k < N; ++k) mem_.controls[k] += dU.segment(k * nu, nu);
      info_.stepLength = 1.0;
      info_.stepNorm = dU.cwiseAbs().maxCoeff();
      return RtiStatus::Ok;
    }
    for (int k = 0; k < N; ++k) mem_.savedControls[k] = mem_.controls[k];
    for (int k = 0; k <= N; ++k) mem_.savedNodes[k] = mem_.nodes[k];
    // The merit at the current point is taken with the measurement already embedded:
    // re-evaluate it when x_0 moved (the linearisation point is the previous prediction).
    double sigma = opt_.meritSigma;
    if (opt_.meritLineSearch) {
      sigma = std::max(sigma, 2.0 * sol_.yConstr.cwiseAbs().maxCoeff());
      mem_.nodes[0] = ws_.embedded;
      double c0 = 0, v0 = 0;
      merit0_ = rollout(&c0, &v0) ? c0 + sigma * v0 : INFINITY;
    }
    double alpha = 1.0;
    for (int t = 0; t <= opt_.maxStepHalvings; ++t, alpha *= 0.5) {
      for (int k = 0; k < N; ++k)
        mem_.controls[k] = mem_.savedControls[k] + alpha * dU.segment(k * nu, nu);
      mem_.nodes[0] = ws_.embedded;
      double c = 0, v = 0;
      if (!rollout(opt_.meritLineSearch ? &c : nullptr, &v)) continue;
      if (opt_.meritLineSearch && !(c + sigma * v <= merit0_ + 1e-12 * std::abs(merit0_))) continue;
      info_.stepLength = alpha;
      info_.stepNorm = alpha * dU.cwiseAbs().maxCoeff();
      return RtiStatus::Ok;
    }
    for (int k = 0; k < N; ++k) mem_.controls[k] = mem_.savedControls[k];
    for (int k = 0; k <= N; ++k) mem_.nodes[k] = mem_.savedNodes[k];
    return RtiStatus::StepRejected;
  }

  // Damped BFGS (Powell): B+ = B - B s s^T B / s^T B s + y y^T / s^T y with y blended toward
  // B s so that s^T y >= 0.2 s^T B s; B starts as the Gauss-Newton Hessian. Writes qp_.H.
  void updateBfgs() {
    RtiBfgs& b = mem_.bfgs;
    if (!b.started) {
      b.hessian = qp_.H;  // upper triangle is what counts
      b.started = true;
    } else if (b.havePair) {
      b.gradientNew = ws_.gradient0;
      b.gradientNew.noalias() += qp_.A.transpose() * b.multipliers;
      b.gradientChange = b.gradientNew - b.gradientOld;
      b.hessianStep.noalias() = b.hessian.template selfadjointView<Eigen::Upper>() * b.step;
      const double sBs = b.step.dot(b.hessianStep), sy = b.step.dot(b.gradientChange);
      if (sBs > 1e-300) {
        const double theta = sy >= 0.2 * sBs ? 1.0 : 0.8 * sBs / (sBs - sy);
        b.gradientChange = theta * b.gradientChange + (1.0 - theta) * b.hessianStep;
        const double syd = b.step.dot(b.gradientChange);
        b.hessian.template selfadjointView<Eigen::Upper>().rankUpdate(b.hessianStep, -1.0 / sBs);
        b.hessian.template selfadjointView<Eigen::Upper>().rankUpdate(b.gradientChange, 1.0 / syd);
      }
      b.havePair = false;
    }
    qp_.H = b.hessian;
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
      ws_.rolloutState = mem_.nodes[k];
      for (int s = 0; s <= d_.steps; ++s) {
        if (cost) {
          if (!p_.node(k, s, ws_.rolloutState, mem_.controls[k], ws_.node, false)) return false;
          if (s < d_.steps) c += h * (0.5 * ws_.node.r.squaredNorm() + ws_.node.c);
          v += violation(ws_.node, d_.nh);
        }
        if (s == d_.steps) break;
        if (!rk_.step(dyn, ws_.rolloutState, mem_.controls[k], h)) return false;
        if (!p_.stateValid(ws_.rolloutState)) return false;
      }
      mem_.nodes[k + 1] = ws_.rolloutState;
      if (cost) {
        if (!p_.controlResidual(k, mem_.controls[k], ws_.controlResidual, ws_.controlJacobian))
          return false;
        c += 0.5 * ws_.controlResidual.squaredNorm();
      }
    }
    if (cost) {
      if (!p_.terminal(mem_.nodes[d_.N], ws_.terminal, false)) return false;
      c += 0.5 * ws_.terminal.r.squaredNorm() + ws_.terminal.c;
      v += violation(ws_.terminal, d_.nhT);
      *cost = c;
      if (viol) *viol = v;
    }
    return true;
  }

  const P& p_;
  OcpDims d_;
  RtiDims dims_;
  RtiOptions opt_;
  Rk4Sensitivity rk_;
  DenseQp qp_;
  QpSolution sol_;
  DenseQpSolver qpSolver_;
  RtiInfo info_;
  bool prepared_ = false;
  int iterations_ = 0;
  double merit0_ = 0;
  RtiMemory mem_;    // the linearisation point, the line search's start, trust radius, BFGS
  RtiWorkspace ws_;  // everything one RTI recomputes (rti_memory.hpp)
  using RowMat = RtiWorkspace::RowMat;
};

}  // namespace tubempc
