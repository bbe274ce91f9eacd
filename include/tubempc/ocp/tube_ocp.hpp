// The tube optimal control problem (method section 3) built automatically from any model and
// bounder: states z = (q, vech Q) (nx + nx(nx+1)/2), controls v = (lambda, kappa, u_x, K)
// (2 + nu + nu nx), dynamics the tube ODE of tube_dynamics.hpp, and at every integrator node
// of every interval (the Fix of method section 2):
//   cost        h ((q - x_ref)^T P (q - x_ref) + trace(P Q) / (nx + 2))   [exact: trace is linear]
//   (7)         u_x,i + sqrt(K_i Q K_i^T) <= hi_i,  u_x,i - sqrt(K_i Q K_i^T) >= lo_i
//   (10)        C_i^T q + sqrt(C_i^T Q C_i) <= c_i
//   domain      |q_j| + sqrt(Q_jj) <= limit_j for the bounder's domain limits (if it has any)
// Control bounds: lambda, kappa in [min, max] (method 8.2), u_x in U, |K_ij| <= Kmax (method 8.4).
// Regularisation (method section 7; without it 32 of the 35 controls have a zero Hessian):
//   dt (u_x - u_ref)^T R (u_x - u_ref) + w_lk ((lambda - lambda_ref)^2 + (kappa - kappa_ref)^2)
//   + w_K |K - K_ref|^2, the references being the heuristic values of method section 4.
// x_0 embeds the measurement as (x_hat, Q_0), Q_0 = eps I unless an initial shape is set
// (the delay-safe hand-over of docs/handover.md: the tube then starts from E(q_0, Q_0)); the solver
// rolls the nodes out after each step (RtiOptions::rolloutNodes) so that every node Q stays
// positive definite (method 8.1).
// "method" = docs/method.md, the project's method page.
#pragma once
#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "tubempc/core/error.hpp"
#include "tubempc/model/dual.hpp"
#include "tubempc/ocp/ocp.hpp"
#include "tubempc/ocp/terminal_ingredients.hpp"
#include "tubempc/tube/dual_tube_jacobian.hpp"
#include "tubempc/tube/tube_dynamics.hpp"
#include "tubempc/tube/tube_jacobian.hpp"

namespace tubempc {

struct TubeOcpSettings {
  int N = 3;                                  ///< shooting intervals
  int steps = 3;                              ///< RK4 steps per interval
  double dt = 0.2;                            ///< interval length [s]
  double eps = 1e-4;                          ///< Q(0) = eps I
  VecX xref;                                  ///< reference state
  VecX uref;                                  ///< centre-input reference (hover)
  VecX Pdiag;                                 ///< state weight P (diagonal)
  VecX Rdiag;                                 ///< centre-input weight R (diagonal), small
  double wLambdaKappa = 1e-4;                 ///< weight pulling lambda, kappa to their references
  double wK = 1e-4;                           ///< weight pulling K to its reference
  double lambdaMin = 0.1, lambdaMax = 100.0;  ///< bounds on lambda (method 8.2, 8.4)
  double kappaMin = 0.1, kappaMax = 1000.0;   ///< bounds on kappa
  double Kmax = 3.0;                          ///< |K_ij| <= Kmax (method 8.4)
  double sqrtFloor = 1e-12;  ///< sqrt(s) is taken of s + sqrtFloor^2: finite derivatives
  double stepFactor = 0.3;   ///< trust region: lambda, kappa change by at most this factor per step
  double Kstep = 0.0;  ///< trust region: a gain entry changes by at most this per step (0: off)
  MatXX PT;            ///< terminal cost (q(T) - x_ref)^T PT (q(T) - x_ref) (empty: none)
  TubeTailRows tail;   ///< terminal rows a^T q(T) + sqrt(C^T Q(T) C) <= b (backup tail)
  /// Terminal containment E(q(T), Q(T)) in E(centre, shape) (the invariant set of
  /// docs/invariant.md) by the smooth sufficient condition of method section 3,
  ///   g = |shape^-1/2 (q - centre)| + sqrt(trace(shape^-1 Q)) <= 1:
  /// Hard, a terminal constraint; Soft, the residual sqrt(2 weight) max(0, g - 1).
  struct TerminalSet {
    /// Backup: no OCP term; the set only serves as the low level's backup (below).
    enum class Mode { None, Hard, Soft, Backup } mode = Mode::None;
    VecX centre;
    MatXX shape;
    double weight = 1e3;
    /// The set's law (u_ref, K_ref): the low level's backup after a tube that ends inside the
    /// set (control/tube_controller.hpp); empty: none.
    VecX input;
    MatXX gain;
  } terminalSet;
  /// Back-off of (7) and (10) at the RK4 nodes: the OCP sees the tube only at its coarse RK4
  /// nodes, the certification (control/tube_certify.hpp) re-integrates it finely and checks
  /// it everywhere, so the OCP keeps this much room. inputBackoff: per input, as a fraction of
  /// its half-range (empty: 0); stateBackoff: per state-constraint row, in its units.
  double inputBackoff = 0.0;
  double stateBackoff = 0.0;
};

/// Detects a bounder that limits its own domain: domainLimits() -> array of {j, limit}
/// meaning |q_j| + sqrt(Q_jj) <= limit.
template <class B>
concept HasDomainLimits = requires(const B& b) {
  b.domainLimits();
};

template <class Dyn>
class TubeOcp {
 public:
  using Layout = typename Dyn::Layout;
  static constexpr int mx = Dyn::nx, mu = Dyn::nu, nz = Dyn::nz, nv = Dyn::nv, nQ = Dyn::nQ;

  TubeOcp(const Dyn& dyn, const TubeOcpSettings& s) : dyn_(dyn), jac_(dyn), s_(s) {
    const auto& sys = dyn_.model().system();
    auto need = [](const VecX& v, int n, const char* name) {
      if (v.size() != n)
        throw InvalidInput(std::string("tube: ") + name + " must have " + std::to_string(n) +
                           " entries");
      if (!v.allFinite()) throw InvalidInput(std::string("tube: ") + name + " is not finite");
    };
    need(s.xref, mx, "xref");
    need(s.uref, mu, "uref");
    need(s.Pdiag, mx, "P");
    need(s.Rdiag, mu, "R");
    if (s.N < 1 || s.steps < 1 || !(s.dt > 0) || !(s.eps > 0))
      throw InvalidInput("tube: N, steps, dt, eps must be positive");
    if (!(s.lambdaMin > 0 && s.lambdaMin <= s.lambdaMax && s.kappaMin > 0 &&
          s.kappaMin <= s.kappaMax && s.Kmax > 0))
      throw InvalidInput(
          "tube: need 0 < lambdaMin <= lambdaMax, 0 < kappaMin <= kappaMax, Kmax > 0");
    if (!(s.inputBackoff >= 0 && s.inputBackoff < 1 && s.stateBackoff >= 0 &&
          std::isfinite(s.stateBackoff)))
      throw InvalidInput("tube: need 0 <= inputBackoff < 1 and a finite stateBackoff >= 0");
    bu_ = s.inputBackoff * 0.5 * (sys.U.hi - sys.U.lo);
    if constexpr (HasDomainLimits<typename std::decay_t<decltype(dyn.bounder())>>)
      for (const auto& [j, lim] : dyn_.bounder().domainLimits()) domain_.push_back({j, lim});
    nDomain_ = static_cast<int>(domain_.size());
    d_.nx = nz;
    d_.nu = nv;
    d_.N = s.N;
    d_.steps = s.steps;
    d_.dt = s.dt;
    d_.nr = mx;
    d_.nh = 2 * mu + sys.X.count() + 2 * nDomain_;
    d_.nru = nv;
    if (s.PT.size() != 0) {
      if (s.PT.rows() != mx || s.PT.cols() != mx || !s.PT.allFinite())
        throw InvalidInput("tube: the terminal weight must be a finite nx x nx matrix");
      Eigen::LLT<MatXX> llt(0.5 * (s.PT + s.PT.transpose()));
      if (llt.info() != Eigen::Success)
        throw InvalidInput("tube: the terminal weight is not positive definite");
      sqrtPT_ = std::sqrt(2.0) * MatXX(llt.matrixU());  // 1/2 |r|^2 = d^T PT d
    }
    const auto& tl = s.tail;
    if (tl.count() &&
        (tl.A.rows() != mx || tl.C.rows() != mx || tl.A.cols() != tl.count() ||
         tl.C.cols() != tl.count() || !tl.A.allFinite() || !tl.C.allFinite() || !tl.b.allFinite()))
      throw InvalidInput("tube: malformed terminal tail rows");
    using TSMode = TubeOcpSettings::TerminalSet::Mode;
    const auto& ts = s.terminalSet;
    if (ts.mode != TSMode::None) {
      if (ts.centre.size() != mx || ts.shape.rows() != mx || ts.shape.cols() != mx ||
          !ts.centre.allFinite() || !ts.shape.allFinite())
        throw InvalidInput("tube: the terminal set must be a finite nx centre and nx x nx shape");
      Eigen::LLT<MatXX> llt(0.5 * (ts.shape + ts.shape.transpose()));
      if (llt.info() != Eigen::Success)
        throw InvalidInput("tube: the terminal set's shape is not positive definite");
      setInv_ = llt.solve(MatXX::Identity(mx, mx));
      setInv_ = (0.5 * (setInv_ + setInv_.transpose())).eval();
      if (ts.mode == TSMode::Soft && !(ts.weight > 0 && std::isfinite(ts.weight)))
        throw InvalidInput("tube: the terminal set's weight must be positive and finite");
    }
    setHard_ = ts.mode == TSMode::Hard;
    setSoft_ = ts.mode == TSMode::Soft;
    d_.nrT = (s.PT.size() ? mx : 0) + (setSoft_ ? 1 : 0);
    d_.nhT = tl.count() + (setHard_ ? 1 : 0);
    d_.nxm = mx;
    sqrtP_ = (2.0 * s.Pdiag).cwiseSqrt();
    // The Jacobian's pattern, traced at the reference with the initial shape eps I (where a
    // bounder of fixed dependence is traced once, if no other point was valid).
    const Vec<nz> zref =
        Layout::packState(Vec<mx>(s.xref), Mat<mx, mx>(s.eps * Mat<mx, mx>::Identity()));
    jac_.fixBounderPattern(zref);
    sparsity_ = jac_.sparsity(zref);
    // Control residual weights: sqrt(2 w) so that 1/2 r^2 = w (.)^2.
    wu_ = VecX::Zero(nv);
    wu_(Layout::kLambda) = std::sqrt(2.0 * s.wLambdaKappa);
    wu_(Layout::kKappa) = std::sqrt(2.0 * s.wLambdaKappa);
    wu_.segment(Layout::kUx, mu) = (2.0 * s.dt * s.Rdiag).cwiseSqrt();
    wu_.tail(mu * mx).setConstant(std::sqrt(2.0 * s.wK));
    vref_.assign(s.N, VecX::Zero(nv));
    flo_.assign(s.N, VecX::Zero(nv));
    fhi_.assign(s.N, VecX::Zero(nv));
    for (auto& v : vref_) v.segment(Layout::kUx, mu) = s.uref;
    ulo_ = VecX(nv);
    uhi_ = VecX(nv);
    ulo_(Layout::kLambda) = s.lambdaMin;
    uhi_(Layout::kLambda) = s.lambdaMax;
    ulo_(Layout::kKappa) = s.kappaMin;
    uhi_(Layout::kKappa) = s.kappaMax;
    ulo_.segment(Layout::kUx, mu) = sys.U.lo;
    uhi_.segment(Layout::kUx, mu) = sys.U.hi;
    ulo_.tail(mu * mx).setConstant(-s.Kmax);
    uhi_.tail(mu * mx).setConstant(s.Kmax);
    // d trace(P Q) / d vech(Q): P_aa on the diagonal, 2 P_ab off it (P diagonal: zero).
    gTrace_ = VecX::Zero(nQ);
    for (int a = 0; a < mx; ++a) gTrace_(symIndex(mx, a, a)) = s.Pdiag(a) / (mx + 2);
    Q0_ = s.eps * Mat<mx, mx>::Identity();
  }

  /// The shape Q_0 that embed() puts at x_0 (default eps I). Real-time safe.
  void setInitialShape(const Mat<mx, mx>& Q0) { Q0_ = Q0; }
  void resetInitialShape() { Q0_ = s_.eps * Mat<mx, mx>::Identity(); }
  const Mat<mx, mx>& initialShape() const { return Q0_; }

  const OcpDims& dims() const { return d_; }
  const Dyn& tubeDynamics() const { return dyn_; }
  const TubeOcpSettings& settings() const { return s_; }
  /// The bounder's domain rows |q_j| + sqrt(Q_jj) <= limit as {j, limit}, and the back-off of
  /// (7) per input, in its units (inputBackoff times the half-range).
  const std::vector<std::pair<int, double>>& domainLimits() const { return domain_; }
  const VecX& inputBackoffs() const { return bu_; }
  /// sqrt(2) U with U^T U = P_T (empty without a terminal weight): 1/2 |r|^2 = d^T P_T d.
  const MatXX& terminalFactor() const { return sqrtPT_; }
  const VecX& ulo(int k) const { return frozen_ ? flo_[k] : ulo_; }
  const VecX& uhi(int k) const { return frozen_ ? fhi_[k] : uhi_; }

  /// The reduced problem of method section 4: lambda, kappa and K fixed at the references,
  /// optimisation over u_x alone (on), or the full problem (off).
  void freezeToReferences(bool on) {
    frozen_ = on;
    if (!on) return;
    for (int k = 0; k < d_.N; ++k) {
      flo_[k] = vref_[k];
      fhi_[k] = vref_[k];
      flo_[k].segment(Layout::kUx, mu) = ulo_.segment(Layout::kUx, mu);
      fhi_[k].segment(Layout::kUx, mu) = uhi_.segment(Layout::kUx, mu);
    }
  }
  bool frozen() const { return frozen_; }

  /// The heuristic references (lambda, kappa, K) of interval k for the regularisation.
  void setReference(int k, const VecX& v) { vref_[k] = v; }
  const VecX& reference(int k) const { return vref_[k]; }

  /// Trust region on lambda and kappa: the tube ODE is far from linear in them (1/lambda),
  /// so one step may change them by at most the factor (1 + stepFactor) or 1/(1 + ...).
  template <class L, class H>
  void limitStep(int, const VecX& v, L&& lo, H&& hi) const {
    for (int i : {Layout::kLambda, Layout::kKappa}) {
      const double f = s_.stepFactor;
      lo(i) = std::max(lo(i), v(i) / (1.0 + f) - v(i));
      hi(i) = std::min(hi(i), v(i) * f);
    }
    if (s_.Kstep > 0)
      for (int i = Layout::kK; i < nv; ++i) {
        lo(i) = std::max(lo(i), -s_.Kstep);
        hi(i) = std::min(hi(i), s_.Kstep);
      }
  }

  /// A superset of the nonzeros of [dF/dz dF/dv] at every point, nz x (nz + nv) of 1.0 / 0.0
  /// (TubeJacobian::sparsity; dynamics() still writes every entry of J).
  const MatXX& dynamicsSparsity() const { return sparsity_; }

  bool dynamics(const VecX& z, const VecX& v, VecX& zdot, MatXX* J) const {
    if (!J) {
      Vec<nz> zd;
      if (!dyn_.template rhs<double>(Vec<nz>(z), Vec<nv>(v), zd)) return false;
      zdot = zd;
      return zdot.allFinite();
    }
    // Exact Jacobian (tube/tube_jacobian.hpp or, for a G(x), tube/dual_tube_jacobian.hpp).
    if (J->rows() != nz || J->cols() != nz + nv) J->resize(nz, nz + nv);
    Vec<nz> zd;
    if (!jac_.eval(Vec<nz>(z), Vec<nv>(v), zd, *J)) return false;
    zdot = zd;
    return zdot.allFinite() && finiteEntries(*J);
  }

  /// Without derivatives (the merit of a line search) only r, c, h and the bounds are
  /// written. The derivatives' zero pattern is fixed: it is written once per NodeEval
  /// (NodeEval::pattern), later calls write the structural entries only.
  bool node(int, int, const VecX& z, const VecX& v, NodeEval& e, bool derivatives) const {
    const auto& sys = dyn_.model().system();
    const Mat<mx, mx> Q = shape(z);
    const bool fresh = derivatives && e.pattern != &nodeTag_;
    if (fresh) {
      // The constant parts: Jr = [diag(sqrtP) 0], g = (0, gTrace, 0), and the zeros of Jh
      // (-0 on the lower rows of (7), the negated upper rows, as a negation of the row gives).
      e.Jr.setZero();
      e.Jr.leftCols(mx).diagonal() = sqrtP_;
      e.g.setZero();
      e.g.segment(mx, nQ) = gTrace_;
      e.Jh.setZero();
      for (int i = 0; i < mu; ++i) e.Jh.row(2 * i + 1).setConstant(-0.0);
      e.pattern = &nodeTag_;
    }
    e.r = sqrtP_.cwiseProduct(z.head(mx) - s_.xref);
    e.c = gTrace_.dot(z.segment(mx, nQ));
    int row = 0;
    // (7): u_x,i +- sqrt(K_i Q K_i^T).
    for (int i = 0; i < mu; ++i) {
      Vec<mx> Ki, QK;
      for (int j = 0; j < mx; ++j) Ki(j) = v(Layout::kIndex(i, j));
      const double ux = v(Layout::kUx + i);
      const double s = quadSqrt(Q, Ki, QK);
      if (derivatives) {
        // ds/dvech(Q) (negated on the lower row), ds/dK_i = (Q K_i)^T / s, and u_x,i.
        quadSqrtGradient(Ki, s, e, row);
        for (int c = mx; c < mx + nQ; ++c) e.Jh(row + 1, c) = -e.Jh(row, c);
        for (int j = 0; j < mx; ++j) {
          e.Jh(row, nz + Layout::kIndex(i, j)) = QK(j) / s;
          e.Jh(row + 1, nz + Layout::kIndex(i, j)) = -QK(j) / s;
        }
        e.Jh(row, nz + Layout::kUx + i) = 1.0;
        e.Jh(row + 1, nz + Layout::kUx + i) = 1.0;
      }
      e.h(row) = ux + s;
      e.hlo(row) = -INFINITY;
      e.hhi(row) = sys.U.hi(i) - bu_(i);
      e.h(row + 1) = ux - s;
      e.hlo(row + 1) = sys.U.lo(i) + bu_(i);
      e.hhi(row + 1) = INFINITY;
      row += 2;
    }
    // (10): C_i^T q + sqrt(C_i^T Q C_i) <= c_i.
    for (int i = 0; i < sys.X.count(); ++i) {
      const Vec<mx> Ci = sys.X.C.col(i);
      Vec<mx> QC;
      const double s = quadSqrt(Q, Ci, QC);
      if (derivatives) {
        quadSqrtGradient(Ci, s, e, row);
        e.Jh.row(row).head(mx) = Ci.transpose();
      }
      e.h(row) = Ci.dot(z.head(mx)) + s;
      e.hlo(row) = -INFINITY;
      e.hhi(row) = sys.X.c(i) - s_.stateBackoff;
      ++row;
    }
    // Bounder domain: +-q_j + sqrt(Q_jj) <= limit.
    for (const auto& [j, lim] : domain_) {
      const int p = mx + symIndex(mx, j, j);
      const double D = std::sqrt(std::max(z(p), 0.0) + s_.sqrtFloor * s_.sqrtFloor);
      for (int sign : {1, -1}) {
        e.h(row) = sign * z(j) + D;
        if (derivatives) {
          e.Jh(row, j) = sign;
          e.Jh(row, p) = 0.5 / D;
        }
        e.hlo(row) = -INFINITY;
        e.hhi(row) = lim;
        ++row;
      }
    }
    return e.h.allFinite() && (!derivatives || finiteEntries(e.Jh));
  }

  /// As node(): without derivatives only r, c, h and the bounds; the derivatives' fixed zero
  /// pattern is written once per NodeEval.
  bool terminal(const VecX& z, NodeEval& e, bool derivatives) const {
    e.c = 0;
    if (derivatives && e.pattern != &terminalTag_) {
      e.g.setZero();
      if (d_.nrT) e.Jr.setZero();
      if (s_.PT.size()) e.Jr.topLeftCorner(mx, mx) = sqrtPT_;
      if (d_.nhT) e.Jh.setZero();
      for (int r = 0; r < s_.tail.count(); ++r) e.Jh.row(r).head(mx) = s_.tail.A.col(r).transpose();
      e.pattern = &terminalTag_;
    }
    if (s_.PT.size()) {
      const Vec<mx> dq = z.head(mx) - s_.xref;  // fixed size: no heap temporary for GEMV
      e.r.head(mx).noalias() = sqrtPT_ * dq;
    }
    const Mat<mx, mx> Q = shape(z);
    if (d_.nhT) {
      const auto& tl = s_.tail;
      for (int r = 0; r < tl.count(); ++r) {
        const Vec<mx> Cr = tl.C.col(r);
        Vec<mx> QC;
        const double hw = quadSqrt(Q, Cr, QC);
        if (derivatives) quadSqrtGradient(Cr, hw, e, r);
        e.h(r) = tl.A.col(r).dot(z.head(mx)) + hw;
        e.hlo(r) = -INFINITY;
        e.hhi(r) = tl.b(r);
      }
    }
    if (setHard_ || setSoft_) {
      // g and its gradient into row `row` of Jh (hard) or of Jr (soft, scaled).
      const int row = setHard_ ? s_.tail.count() : (s_.PT.size() ? mx : 0);
      const Vec<mx> d = z.head(mx) - s_.terminalSet.centre;
      const Vec<mx> Rd = setInv_ * d;
      const double fl = s_.sqrtFloor * s_.sqrtFloor;
      const double g1 = std::sqrt(std::max(d.dot(Rd), 0.0) + fl);
      double tr = 0;
      for (int a = 0; a < mx; ++a)
        for (int b = 0; b < mx; ++b) tr += setInv_(a, b) * Q(a, b);
      const double g2 = std::sqrt(std::max(tr, 0.0) + fl);
      const double g = g1 + g2;
      auto grad = [&](auto&& J, double scale) {
        for (int a = 0; a < mx; ++a) J(a) = scale * Rd(a) / g1;
        for (int a = 0; a < mx; ++a)
          for (int b = a; b < mx; ++b)
            J(mx + symIndex(mx, a, b)) =
                scale * (a == b ? setInv_(a, a) : 2.0 * setInv_(a, b)) / (2.0 * g2);
      };
      if (setHard_) {
        if (derivatives) grad(e.Jh.row(row), 1.0);
        e.h(row) = g;
        e.hlo(row) = -INFINITY;
        e.hhi(row) = 1.0;
      } else {
        const double w = std::sqrt(2.0 * s_.terminalSet.weight);
        e.r(row) = w * std::max(g - 1.0, 0.0);
        if (derivatives) {
          if (g > 1.0)
            grad(e.Jr.row(row), w);
          else
            e.Jr.row(row).head(nz).setZero();  // the gradient's entries of an earlier call
        }
      }
    }
    return e.h.allFinite() && e.r.allFinite();
  }

  bool controlResidual(int k, const VecX& v, VecX& r, MatXX& J) const {
    r = wu_.cwiseProduct(v - vref_[k]);
    J.setZero();
    J.diagonal() = wu_;
    return true;
  }

  void embed(const VecX& xm, VecX& z0) const {
    z0.head(mx) = xm;
    packSym<mx>(Q0_, z0.template tail<nQ>());
  }

  /// Q positive definite and everything finite (method 8.1).
  bool stateValid(const VecX& z) const {
    if (!z.allFinite()) return false;
    Mat<mx, mx> Q;
    unpackSym<mx>(z.tail(nQ), Q);
    Eigen::LLT<Mat<mx, mx>> llt(Q);
    return llt.info() == Eigen::Success;
  }

  /// Packs controls; unpacks the tube at a state.
  static Vec<mx> centre(const VecX& z) { return z.head(mx); }
  static Mat<mx, mx> shape(const VecX& z) {
    Mat<mx, mx> Q;
    unpackSym<mx>(z.tail(nQ), Q);
    return Q;
  }

 private:
  // J.allFinite(), cheaper: an inf or NaN never leaves a sum, so a finite sum means finite
  // entries, and only a sum that is not finite (a non-finite entry, or an overflow) needs the
  // entry by entry test (allFinite() tests entry by entry). Eight running packet sums of
  // aligned loads: the additions' latency, not the loads, bounded four sums (J has 6500
  // entries for the quadrotor, checked at every RK4 stage).
  static bool finiteEntries(const MatXX& J) {
    namespace ei = Eigen::internal;
    using P = ei::packet_traits<double>::type;
    constexpr int w = ei::unpacket_traits<P>::size;
    const double* p = J.data();
    const Eigen::Index n = J.size();
    double sum = 0.0;
    Eigen::Index i = 0;
    for (; i < n && reinterpret_cast<std::uintptr_t>(p + i) % sizeof(P) != 0; ++i) sum += p[i];
    P a[8];
    for (P& x : a) x = ei::pset1<P>(0.0);
    for (; i + 8 * w <= n; i += 8 * w)
      for (int k = 0; k < 8; ++k) a[k] = ei::padd(a[k], ei::pload<P>(p + i + k * w));
    for (int k = 1; k < 8; ++k) a[0] = ei::padd(a[0], a[k]);
    sum += ei::predux(a[0]);
    for (; i < n; ++i) sum += p[i];
    return std::isfinite(sum) || J.allFinite();
  }

  // s = sqrt(a^T Q a + floor^2), and Qa = Q a (the sums in the order of j).
  double quadSqrt(const Mat<mx, mx>& Q, const Vec<mx>& a, Vec<mx>& Qa) const {
    Qa.setZero();
    for (int j = 0; j < mx; ++j) Qa += Q.col(j) * a(j);  // Q symmetric: row i = column i
    return std::sqrt(std::max(a.dot(Qa), 0.0) + s_.sqrtFloor * s_.sqrtFloor);
  }
  // ds/dvech(Q) = a_i a_j (2 off the diagonal) / (2 s) into row `row` of e.Jh.
  static void quadSqrtGradient(const Vec<mx>& a, double s, NodeEval& e, int row) {
    for (int i = 0, k = mx; i < mx; ++i)
      for (int j = i; j < mx; ++j, ++k)
        e.Jh(row, k) = (i == j ? 1.0 : 2.0) * a(i) * a(j) / (2.0 * s);
  }

  Dyn dyn_;
  /// The exact Jacobian of the tube ODE for dynamics(): structured, or by duals for a G(x).
  std::conditional_t<Dyn::kStateGain, DualTubeJacobian<Dyn>, TubeJacobian<Dyn>> jac_;
  MatXX sparsity_;  ///< its pattern (dynamicsSparsity())
  TubeOcpSettings s_;
  OcpDims d_;
  std::vector<std::pair<int, double>> domain_;
  int nDomain_ = 0;
  VecX sqrtP_, wu_, ulo_, uhi_, gTrace_, bu_;
  MatXX sqrtPT_;
  Mat<mx, mx> setInv_ = Mat<mx, mx>::Zero();  ///< the terminal set's shape^-1 (fixed size: no heap)
  bool setHard_ = false, setSoft_ = false;
  Mat<mx, mx> Q0_;
  std::vector<VecX> vref_, flo_, fhi_;
  bool frozen_ = false;
  // Tags of the derivatives' zero patterns that node() and terminal() write (NodeEval::pattern).
  char nodeTag_ = 0, terminalTag_ = 0;
};

}  // namespace tubempc
