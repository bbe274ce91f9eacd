// Certainty-equivalent MPC for any input-affine model (method section 7): the nominal model
// x' = f(x, q_w) + G u, cost  int (x - x_ref)^T P (x - x_ref) + (u - u_ref)^T R (u - u_ref) dt
// + (x_N - x_ref)^T P_T (x_N - x_ref) (P_T optional, e.g. the hover LQR cost-to-go), the input
// box, and the state constraints C^T x <= c at every integrator node.
//
// Soft state constraints (softWeight in (0, inf), docs/run.md "The certainty-equivalent
// baseline"): an exact L1 penalty, as acados and ACADO soften constraints. Each interval k gets
// one slack s_k,i >= 0 per constraint row i, appended to its controls (u_k = [u; s_k]), and the
// path constraint becomes C_i^T x - s_k,i <= c_i at every node of interval k, with the cost
//   int_0^T w s(t) + rho/2 s(t)^2 dt  =  sum_k dt (w s_k,i + rho/2 s_k,i^2).
// With dt w above the sum of the hard problem's multipliers of row i over the nodes of an
// interval, the soft solution is the hard one wherever the hard problem is feasible; where it
// is not, the QP stays feasible and trades the excess against tracking. rho only makes the QP
// strictly convex in s (its gradient vanishes at s = 0: exactness is kept). The terminal row is
// dropped: the end node of the last interval is x_N and carries it with slack s_N-1.
//
// The node residual has one row per state of positive weight only (a zero weight's row is a
// zero Jacobian row the solver would scan and skip at every node: docs/performance.md), and
// the derivatives and bounds of a node, which are constants, are written once per NodeEval
// (NodeEval::pattern).
#pragma once
#include <Eigen/Cholesky>
#include <cmath>
#include <vector>

#include "tubempc/core/error.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/linearization.hpp"
#include "tubempc/ocp/ocp.hpp"

namespace tubempc {

struct CeOcpSettings {
  int N = 6;        ///< shooting intervals
  int steps = 3;    ///< RK4 steps per interval
  double dt = 0.2;  ///< interval length [s]
  VecX xref;        ///< reference state
  VecX uref;        ///< input reference (e.g. hover)
  VecX Pdiag;       ///< state weight (diagonal)
  VecX Rdiag;       ///< input weight (diagonal): regularises the QP
  MatXX PT;         ///< terminal weight, symmetric positive definite (empty: none)
  /// The L1 weight w of the slacks [cost per unit of excess and second]: soft constraints
  /// with slack controls when in (0, inf); 0 or inf: hard constraints, no slacks.
  double softWeight = 0;
  double softQuadratic = 1e-2;  ///< rho of rho/2 int s^2 dt (strict convexity in s)
};

template <InputAffineModel M>
class CeOcp {
 public:
  static constexpr int nx = M::nx, nu = M::nu, nw = M::nw;

  CeOcp(const M& model, const CeOcpSettings& s) : m_(model), s_(s) {
    checkStateGain(m_);
    const auto& sys = m_.system();
    auto need = [](const VecX& v, int n, const char* name) {
      if (v.size() != n)
        throw InvalidInput(std::string("ce: ") + name + " must have " + std::to_string(n) +
                           " entries");
      if (!v.allFinite()) throw InvalidInput(std::string("ce: ") + name + " is not finite");
    };
    need(s.xref, nx, "xref");
    need(s.uref, nu, "uref");
    need(s.Pdiag, nx, "P");
    need(s.Rdiag, nu, "R");
    if (s.N < 1 || s.steps < 1 || !(s.dt > 0))
      throw InvalidInput("ce: N, steps, dt must be positive");
    if ((s.Pdiag.array() < 0).any() || (s.Rdiag.array() < 0).any())
      throw InvalidInput("ce: weights must be non-negative");
    if (!(s.softWeight >= 0)) throw InvalidInput("ce: soft_weight must be >= 0 (0, inf: hard)");
    if (!(s.softQuadratic > 0) || !std::isfinite(s.softQuadratic))
      throw InvalidInput("ce: the slacks' quadratic weight must be positive and finite");
    const int nX = sys.X.count();
    ns_ = s.softWeight > 0 && std::isfinite(s.softWeight) ? nX : 0;
    d_.nx = nx;
    d_.nu = nu + ns_;
    sparsity_ = nominalDynamicsSparsity(lin_, m_, nx + d_.nu);
    d_.N = s.N;
    d_.steps = s.steps;
    d_.dt = s.dt;
    for (int i = 0; i < nx; ++i)
      if (s.Pdiag(i) > 0) rows_.push_back(i);
    d_.nr = static_cast<int>(rows_.size());
    d_.nh = nX;
    d_.nru = nu + ns_;
    d_.nrT = s.PT.size() ? nx : 0;
    d_.nhT = ns_ ? 0 : nX;
    d_.nxm = nx;
    sqrtP_ = (2.0 * s.Pdiag).cwiseSqrt();
    sqrtRs_.resize(nu + ns_);
    sqrtRs_.head(nu) = (2.0 * s.dt * s.Rdiag).cwiseSqrt();
    sqrtRs_.tail(ns_).setConstant(std::sqrt(s.dt * s.softQuadratic));
    if (d_.nrT) {
      if (s.PT.rows() != nx || s.PT.cols() != nx || !s.PT.allFinite())
        throw InvalidInput("ce: the terminal weight must be a finite nx x nx matrix");
      Eigen::LLT<MatXX> llt(0.5 * (s.PT + s.PT.transpose()));
      if (llt.info() != Eigen::Success)
        throw InvalidInput("ce: the terminal weight is not positive definite");
      sqrtPT_ = std::sqrt(2.0) * MatXX(llt.matrixU());  // 1/2 |r|^2 = d^T PT d
      sqrtPTxref_ = sqrtPT_ * s.xref;
    }
    ulo_ = VecX::Zero(nu + ns_);
    uhi_ = VecX::Constant(nu + ns_, INFINITY);
    u0_ = VecX::Zero(nu + ns_);
    ulo_.head(nu) = sys.U.lo;
    uhi_.head(nu) = sys.U.hi;
    u0_.head(nu) = s.uref;
  }

  const OcpDims& dims() const { return d_; }
  const M& model() const { return m_; }
  const CeOcpSettings& settings() const { return s_; }
  const VecX& ulo(int) const { return ulo_; }
  const VecX& uhi(int) const { return uhi_; }
  /// Slacks per interval (0: hard constraints). A control is [u (nu); s (slacks())].
  int slacks() const { return ns_; }
  /// The start control of every interval: u_ref, slacks zero.
  const VecX& startControl() const { return u0_; }
  /// Where [F_x F_u] may be nonzero: the traced A, G, zero slack columns (ocp/ocp.hpp).
  const MatXX& dynamicsSparsity() const { return sparsity_; }

  bool dynamics(const VecX& x, const VecX& u, VecX& xdot, MatXX* J) const {
    if (J) J->rightCols(ns_).setZero();  // the slacks do not enter the dynamics
    return nominalDynamics(lin_, m_, x, u, xdot, J);
  }

  bool node(int, int s, const VecX& x, const VecX& u, NodeEval& e, bool) const {
    if (e.pattern != &nodeTag_) {
      e.Jr.setZero();
      for (int i = 0; i < d_.nr; ++i) e.Jr(i, rows_[i]) = sqrtP_(rows_[i]);
      constantConstraintParts(true, e);
      e.pattern = &nodeTag_;
    }
    for (int i = 0; i < d_.nr; ++i) {
      const int j = rows_[i];
      e.r(i) = sqrtP_(j) * (x(j) - s_.xref(j));
    }
    e.c = 0;
    e.g.setZero();
    // The slack cost dt w s_k is constant over the interval: put it all on node 0 (weight
    // h = dt / steps), so that the solver pulls back one smooth term per interval, not steps.
    if (ns_ && s == 0) {
      const double w = s_.steps * s_.softWeight;
      e.c = w * u.tail(ns_).sum();
      e.g.tail(ns_).setConstant(w);
    }
    constraints(x, &u, e);
    return true;
  }

  bool terminal(const VecX& x, NodeEval& e, bool) const {
    if (e.pattern != &terminalTag_) {
      if (d_.nrT) {
        e.Jr.setZero();
        e.Jr.leftCols(nx) = sqrtPT_;
      }
      if (d_.nhT) constantConstraintParts(false, e);
      e.pattern = &terminalTag_;
    }
    if (d_.nrT) {
      e.r.noalias() = sqrtPT_ * x;
      e.r -= sqrtPTxref_;
    }
    e.c = 0;
    e.g.setZero();
    if (d_.nhT) constraints(x, nullptr, e);
    return true;
  }

  bool controlResidual(int, const VecX& u, VecX& r, MatXX& J) const {
    r.head(nu) = u.head(nu) - s_.uref;
    r.tail(ns_) = u.tail(ns_);
    r.array() *= sqrtRs_.array();
    J.setZero();
    J.diagonal() = sqrtRs_;
    return true;
  }

  void embed(const VecX& xm, VecX& x0) const { x0 = xm; }
  bool stateValid(const VecX& x) const { return x.allFinite(); }

 private:
  // C^T x (- s) <= c; u == nullptr at the terminal node (hard mode only).
  void constraints(const VecX& x, const VecX* u, NodeEval& e) const {
    const auto& X = m_.system().X;
    if (X.count() == 0) return;
    e.h.noalias() = X.C.transpose() * x;
    if (ns_ && u) e.h -= u->tail(ns_);
  }
  // The constraints' Jacobian [C^T (-I)] and bounds (-inf, c]: the same at every node.
  void constantConstraintParts(bool slacks, NodeEval& e) const {
    const auto& X = m_.system().X;
    if (X.count() == 0) return;
    e.Jh.setZero();
    e.Jh.leftCols(nx) = X.C.transpose();
    if (ns_ && slacks) e.Jh.rightCols(ns_).diagonal().setConstant(-1.0);
    e.hhi = X.c;
    e.hlo.setConstant(-INFINITY);
  }

  M m_;
  StructuredLinearization<M> lin_{m_};  ///< A of the dynamics (after m_: it traces m_)
  CeOcpSettings s_;
  OcpDims d_;
  int ns_ = 0;
  std::vector<int> rows_;  ///< the states of positive weight: the node residual's rows
  // Tags of the constant parts a NodeEval holds (NodeEval::pattern): a node's, the terminal's.
  char nodeTag_ = 0, terminalTag_ = 0;
  VecX sqrtP_, sqrtRs_, sqrtPTxref_, ulo_, uhi_, u0_;
  MatXX sqrtPT_;
  MatXX sparsity_;
};

}  // namespace tubempc
