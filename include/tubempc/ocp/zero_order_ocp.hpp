// The centre problem of the zero-order tube mode (method section 10): the tube OCP of
// ocp/tube_ocp.hpp with the tube's shape Q fixed at a propagation, so that only the centre
// q and its inputs u_x remain (the size of the certainty-equivalent problem). At node s of
// interval k, with Q_ks the propagated shape and K_k the interval's fixed gain,
//   (7)     lo_i + b_i + max_s sqrt(K_k,i Q_ks K_k,i^T) <= u_x,i <= hi_i - b_i - max_s (...)
//   (10)    C_i^T q <= c_i - stateBackoff - sqrt(C_i^T Q_ks C_i)
//   domain  +-q_j <= limit_j - sqrt((Q_ks)_jj)
//   tail    a_r^T q(T) <= b_r - sqrt(C_r^T Q(T) C_r)
// (the Q-dependent terms of the tube OCP as constant back-offs), the cost that of the tube OCP
// without its constant parts (trace(P Q) and the pulls of the fixed lambda, kappa, K):
// h (q - x_ref)^T P (q - x_ref) per node, dt (u_x - u_ref)^T R (u_x - u_ref), P_T.
// The back-offs come from setBackoffs() before each preparation (control/tube_controller.hpp);
// the tube of the solution is certified afterwards, so the zero-order approximation (Q of the
// previous centre path) costs optimality, never safety. No allocation after construction.
// As in ocp/ce_ocp.hpp, the node residual has a row per state of positive weight only, and the
// constant Jacobians are written once per NodeEval (NodeEval::pattern).
// "method" = docs/method.md, the project's method page.
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

#include "tubempc/core/error.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/linearization.hpp"
#include "tubempc/ocp/ocp.hpp"
#include "tubempc/ocp/tube_ocp.hpp"

namespace tubempc {

template <class Dyn>
class ZeroOrderOcp {
 public:
  static constexpr int nx = Dyn::nx, nu = Dyn::nu, nw = Dyn::nw;

  /// Why the settings have no zero-order problem, or nullptr: a terminal set in the OCP (hard
  /// or soft) couples q(T) and Q(T) in one root that the mode does not split.
  static const char* unsupported(const TubeOcpSettings& s) {
    using Mode = TubeOcpSettings::TerminalSet::Mode;
    if (s.terminalSet.mode == Mode::Hard || s.terminalSet.mode == Mode::Soft)
      return "the zero-order tube mode needs tube.terminal_set = \"none\" or \"backup\" (a "
             "hard or soft terminal set is a term of the full tube OCP)";
    return nullptr;
  }

  /// The centre problem of `tube` (its weights, bounds, back-offs and tail rows; a terminal set
  /// only as the backup: see unsupported()).
  explicit ZeroOrderOcp(const TubeOcp<Dyn>& tube)
      : dyn_(tube.tubeDynamics()),
        s_(tube.settings()),
        domain_(tube.domainLimits()),
        bu_(tube.inputBackoffs()),
        sqrtPT_(tube.terminalFactor()) {
    const auto& sys = dyn_.model().system();
    nX_ = sys.X.count();
    d_.nx = nx;
    d_.nu = nu;
    sparsity_ = nominalDynamicsSparsity(dyn_.linearization(), dyn_.model(), nx + nu);
    d_.N = s_.N;
    d_.steps = s_.steps;
    d_.dt = s_.dt;
    for (int i = 0; i < nx; ++i)
      if (s_.Pdiag(i) > 0) rows_.push_back(i);
    d_.nr = static_cast<int>(rows_.size());
    d_.nh = nX_ + 2 * static_cast<int>(domain_.size());
    d_.nru = nu;
    d_.nrT = s_.PT.size() ? nx : 0;
    d_.nhT = s_.tail.count();
    d_.nxm = nx;
    sqrtP_ = (2.0 * s_.Pdiag).cwiseSqrt();
    sqrtR_ = (2.0 * s_.dt * s_.Rdiag).cwiseSqrt();
    const int nodes = d_.N * (d_.steps + 1);
    pathBackoff_ = MatXX::Zero(d_.nh, nodes);
    tailBackoff_ = VecX::Zero(d_.nhT);
    ulo_.assign(d_.N, VecX(sys.U.lo));
    uhi_.assign(d_.N, VecX(sys.U.hi));
  }

  /// The back-offs of the shapes Q[k * steps + s] (node s of interval k, N steps + 1 entries)
  /// and the gains K[k] (N entries). Real-time safe; false if a back-off is not finite.
  template <class Shapes, class Gains>
  bool setBackoffs(const Shapes& Q, const Gains& K) {
    const auto& sys = dyn_.model().system();
    const int S = d_.steps;
    for (int k = 0; k < d_.N; ++k) {
      Vec<nu> b7 = Vec<nu>::Zero();
      for (int s = 0; s <= S; ++s) {
        const Mat<nx, nx>& Qn = Q[k * S + s];
        for (int i = 0; i < nu; ++i) {
          const Vec<nx> Ki = K[k].row(i).transpose();
          b7(i) = std::max(b7(i), rootQuad(Qn, Ki));
        }
        auto col = pathBackoff_.col(k * (S + 1) + s);
        for (int r = 0; r < nX_; ++r) col(r) = rootQuad(Qn, Vec<nx>(sys.X.C.col(r)));
        int row = nX_;
        for (const auto& [j, lim] : domain_) {
          col(row++) = std::sqrt(std::max(Qn(j, j), 0.0));
          col(row++) = std::sqrt(std::max(Qn(j, j), 0.0));
        }
      }
      // (7): a box on u_x; where the back-off leaves no room, the box closes at its middle
      // (the tube of that interval cannot satisfy (7): certification will say so).
      for (int i = 0; i < nu; ++i) {
        double lo = sys.U.lo(i) + bu_(i) + b7(i), hi = sys.U.hi(i) - bu_(i) - b7(i);
        if (lo > hi) lo = hi = 0.5 * (lo + hi);
        ulo_[k](i) = lo;
        uhi_[k](i) = hi;
      }
    }
    const Mat<nx, nx>& QT = Q[d_.N * S];
    for (int r = 0; r < d_.nhT; ++r) tailBackoff_(r) = rootQuad(QT, Vec<nx>(s_.tail.C.col(r)));
    return pathBackoff_.allFinite() && tailBackoff_.allFinite();
  }

  const OcpDims& dims() const { return d_; }
  const TubeOcpSettings& settings() const { return s_; }
  const VecX& ulo(int k) const { return ulo_[k]; }
  const VecX& uhi(int k) const { return uhi_[k]; }
  /// The back-off of path row r at node s of interval k (for tests and reports).
  double pathBackoff(int k, int s, int r) const { return pathBackoff_(r, k * (d_.steps + 1) + s); }

  /// Where [F_x F_u] may be nonzero: the traced A and G (ocp/ocp.hpp).
  const MatXX& dynamicsSparsity() const { return sparsity_; }

  bool dynamics(const VecX& x, const VecX& u, VecX& xdot, MatXX* J) const {
    return nominalDynamics(dyn_.linearization(), dyn_.model(), x, u, xdot, J);
  }

  bool node(int k, int s, const VecX& x, const VecX&, NodeEval& e, bool) const {
    const auto& sys = dyn_.model().system();
    if (e.pattern != &nodeTag_) {
      e.Jr.setZero();
      for (int i = 0; i < d_.nr; ++i) e.Jr(i, rows_[i]) = sqrtP_(rows_[i]);
      e.Jh.setZero();
      for (int r = 0; r < nX_; ++r) e.Jh.row(r).head(nx) = sys.X.C.col(r).transpose();
      int row = nX_;
      for (const auto& [j, lim] : domain_)
        for (int sign : {1, -1}) e.Jh(row++, j) = sign;
      e.pattern = &nodeTag_;
    }
    for (int i = 0; i < d_.nr; ++i) {
      const int j = rows_[i];
      e.r(i) = sqrtP_(j) * (x(j) - s_.xref(j));
    }
    e.c = 0;
    e.g.setZero();
    const auto b = pathBackoff_.col(k * (d_.steps + 1) + s);
    for (int r = 0; r < nX_; ++r) {
      e.h(r) = sys.X.C.col(r).dot(x);
      e.hlo(r) = -INFINITY;
      e.hhi(r) = sys.X.c(r) - s_.stateBackoff - b(r);
    }
    int row = nX_;
    for (const auto& [j, lim] : domain_) {
      for (int sign : {1, -1}) {
        e.h(row) = sign * x(j);
        e.hlo(row) = -INFINITY;
        e.hhi(row) = lim - b(row);
        ++row;
      }
    }
    return true;
  }

  bool terminal(const VecX& x, NodeEval& e, bool) const {
    e.c = 0;
    e.g.setZero();
    if (e.pattern != &terminalTag_) {
      if (d_.nrT) {
        e.Jr.setZero();
        e.Jr.leftCols(nx) = sqrtPT_;
      }
      if (d_.nhT) {
        e.Jh.setZero();
        for (int r = 0; r < d_.nhT; ++r) e.Jh.row(r).head(nx) = s_.tail.A.col(r).transpose();
      }
      e.pattern = &terminalTag_;
    }
    if (d_.nrT) {
      const Vec<nx> dq = x - s_.xref;
      e.r.head(nx).noalias() = sqrtPT_ * dq;
    }
    if (d_.nhT) {
      for (int r = 0; r < d_.nhT; ++r) {
        e.h(r) = s_.tail.A.col(r).dot(x);
        e.hlo(r) = -INFINITY;
        e.hhi(r) = s_.tail.b(r) - tailBackoff_(r);
      }
    }
    return true;
  }

  bool controlResidual(int, const VecX& u, VecX& r, MatXX& J) const {
    r = sqrtR_.cwiseProduct(u - s_.uref);
    J.setZero();
    J.diagonal() = sqrtR_;
    return true;
  }

  void embed(const VecX& xm, VecX& x0) const { x0 = xm; }
  bool stateValid(const VecX& x) const { return x.allFinite(); }

 private:
  static double rootQuad(const Mat<nx, nx>& Q, const Vec<nx>& a) {
    return std::sqrt(std::max(a.dot(Q * a), 0.0));
  }

  Dyn dyn_;
  TubeOcpSettings s_;
  std::vector<std::pair<int, double>> domain_;
  VecX bu_;
  int nX_ = 0;
  std::vector<int> rows_;  ///< the states of positive weight: the node residual's rows
  // Tags of the constant Jacobians a NodeEval holds (NodeEval::pattern).
  char nodeTag_ = 0, terminalTag_ = 0;
  OcpDims d_;
  VecX sqrtP_, sqrtR_;
  MatXX sqrtPT_, sparsity_;
  MatXX pathBackoff_;  ///< path rows x nodes (N (steps + 1))
  VecX tailBackoff_;
  std::vector<VecX> ulo_, uhi_;
};

}  // namespace tubempc
