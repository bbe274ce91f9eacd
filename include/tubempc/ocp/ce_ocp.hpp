// Certainty-equivalent MPC for any input-affine model (spec section 7): the nominal model
// x' = f(x, q_w) + G u, cost  int (x - x_ref)^T P (x - x_ref) + (u - u_ref)^T R (u - u_ref) dt
// + (x_N - x_ref)^T P_T (x_N - x_ref), the input box, and the state constraints C^T x <= c at
// every integrator node.
#pragma once
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/derivatives.hpp"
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
  VecX PTdiag;      ///< terminal weight (diagonal; empty: none)
};

template <InputAffineModel M>
class CeOcp {
 public:
  static constexpr int nx = M::nx, nu = M::nu, nw = M::nw;

  CeOcp(const M& model, const CeOcpSettings& s) : m_(model), s_(s) {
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
    if (s.PTdiag.size() != 0) need(s.PTdiag, nx, "P_T");
    if (s.N < 1 || s.steps < 1 || !(s.dt > 0))
      throw InvalidInput("ce: N, steps, dt must be positive");
    if ((s.Pdiag.array() < 0).any() || (s.Rdiag.array() < 0).any())
      throw InvalidInput("ce: weights must be non-negative");
    d_.nx = nx;
    d_.nu = nu;
    d_.N = s.N;
    d_.steps = s.steps;
    d_.dt = s.dt;
    d_.nr = nx;
    d_.nh = sys.X.count();
    d_.nru = nu;
    d_.nrT = s.PTdiag.size() ? nx : 0;
    d_.nhT = sys.X.count();
    d_.nxm = nx;
    sqrtP_ = (2.0 * s.Pdiag).cwiseSqrt();
    sqrtR_ = (2.0 * s.dt * s.Rdiag).cwiseSqrt();
    if (d_.nrT) sqrtPT_ = (2.0 * s.PTdiag).cwiseSqrt();
    ulo_ = sys.U.lo;
    uhi_ = sys.U.hi;
  }

  const OcpDims& dims() const { return d_; }
  const M& model() const { return m_; }
  const CeOcpSettings& settings() const { return s_; }
  const VecX& ulo(int) const { return ulo_; }
  const VecX& uhi(int) const { return uhi_; }

  bool dynamics(const VecX& x, const VecX& u, VecX& xdot, MatXX* J) const {
    const auto& sys = m_.system();
    const Vec<nx> xx = x;
    Vec<nx> fx;
    if (J) {
      Mat<nx, nx> A;
      Mat<nx, nw> B;
      linearize(m_, xx, sys.W.q, A, B, &fx);
      J->leftCols(nx) = A;
      J->rightCols(nu) = sys.G;
    } else {
      m_.template f<double>(xx, sys.W.q, fx);
    }
    xdot = fx;
    xdot.noalias() += sys.G * u;
    return xdot.allFinite();
  }

  bool node(int, int, const VecX& x, const VecX&, NodeEval& e, bool) const {
    e.r = sqrtP_.cwiseProduct(x - s_.xref);
    e.Jr.setZero();
    e.Jr.leftCols(nx).diagonal() = sqrtP_;
    e.c = 0;
    e.g.setZero();
    constraints(x, e);
    return true;
  }

  bool terminal(const VecX& x, NodeEval& e, bool) const {
    if (d_.nrT) {
      e.r = sqrtPT_.cwiseProduct(x - s_.xref);
      e.Jr.setZero();
      e.Jr.leftCols(nx).diagonal() = sqrtPT_;
    }
    e.c = 0;
    e.g.setZero();
    constraints(x, e);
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
  void constraints(const VecX& x, NodeEval& e) const {
    const auto& X = m_.system().X;
    if (X.count() == 0) return;
    e.h.noalias() = X.C.transpose() * x;
    e.Jh.setZero();
    e.Jh.leftCols(nx) = X.C.transpose();
    e.hhi = X.c;
    e.hlo.setConstant(-INFINITY);
  }

  M m_;
  CeOcpSettings s_;
  OcpDims d_;
  VecX sqrtP_, sqrtR_, sqrtPT_, ulo_, uhi_;
};

}  // namespace tubempc
