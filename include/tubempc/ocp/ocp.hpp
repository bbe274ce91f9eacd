// A discretised optimal control problem for the real-time iteration (method section 7):
// N shooting intervals of length dt with piecewise-constant controls, `steps` RK4 steps
// per interval, and costs and constraints evaluated at every integrator node:
//
//   minimise   sum_k sum_{s<steps} h (1/2 |r(x_ks, u_k)|^2 + c(x_ks, u_k))
//            + sum_k 1/2 |r_u(u_k)|^2 + 1/2 |r_T(x_N)|^2 + c_T(x_N)
//   subject to x_k,s+1 = RK4(x_ks, u_k, h),  x_0 = the embedded measurement,
//              ulo <= u_k <= uhi,
//              hlo <= h(x_ks, u_k) <= hhi   at every node s = 0..steps of every interval
//                                           (both ends: the control changes there),
//              hTlo <= h_T(x_N) <= hThi.
//
// r is a least-squares residual (Gauss-Newton Hessian), c a smooth term with exact
// gradient and, optionally, Hessian (the tube's trace(P Q) is linear). A problem class
// provides the functions below; the solver owns all workspaces.
//
// Optional members, detected by the solver:
//   const MatXX& dynamicsSparsity() const   nx x (nx + nu), != 0 wherever [F_x F_u] may be
//       nonzero at any (x, u) (a superset is fine). The integrator then lists the nonzeros
//       of F_x once instead of scanning F_x at every RK4 stage (integrator/rk4_sensitivity.hpp);
//       every preparation checks its first stage against the pattern and falls back to the
//       scan if an entry outside it is nonzero.
//   void limitStep(int k, const VecX& u, lo, hi) const   tightens the QP's step bounds of
//       interval k (a trust region on strongly nonlinear controls).
#pragma once
#include <concepts>

#include "tubempc/core/types.hpp"

namespace tubempc {

struct OcpDims {
  int nx = 0;     ///< states
  int nu = 0;     ///< controls per interval
  int N = 0;      ///< shooting intervals
  int steps = 1;  ///< RK4 steps per interval
  double dt = 0;  ///< interval length [s]
  int nr = 0;     ///< least-squares residuals per node
  int nh = 0;     ///< path constraints per node
  int nru = 0;    ///< least-squares residuals on the controls of one interval
  int nrT = 0;    ///< terminal residuals
  int nhT = 0;    ///< terminal constraints
  int nxm = 0;    ///< size of the measurement embedded into x_0 (x_0 = embed(x_hat))

  double h() const { return dt / steps; }
  int nz() const { return nx + nu; }
};

/// What a problem fills at one node. Sized by the solver from OcpDims.
struct NodeEval {
  NodeEval() = default;
  NodeEval(int nx, int nu, int nr, int nh)
      : r(VecX::Zero(nr)),
        Jr(MatXX::Zero(nr, nx + nu)),
        g(VecX::Zero(nx + nu)),
        H(MatXX::Zero(nx + nu, nx + nu)),
        h(VecX::Zero(nh)),
        Jh(MatXX::Zero(nh, nx + nu)),
        hlo(VecX::Constant(nh, -INFINITY)),
        hhi(VecX::Constant(nh, INFINITY)) {}
  VecX r;        ///< residual r
  MatXX Jr;      ///< dr/d(x, u)
  double c = 0;  ///< smooth term c
  VecX g;        ///< dc/d(x, u)
  MatXX H;       ///< d2c/d(x, u)^2, read only when hasHessian
  bool hasHessian = false;
  VecX h;         ///< constraint values
  MatXX Jh;       ///< dh/d(x, u)
  VecX hlo, hhi;  ///< constraint bounds
  /// Set by a problem whose derivatives have a fixed zero pattern: the tag of the pattern the
  /// matrices hold (written whole once, later only its structural entries). nullptr: none; a
  /// caller that writes into the matrices itself must reset it.
  const void* pattern = nullptr;
};

/// The interface the RTI solver needs (all calls real-time safe: no allocation, no throw;
/// false means "undefined here", e.g. a bounder outside its domain).
template <class P>
concept OcpProblem = requires(const P& p, const VecX& x, const VecX& u, VecX& xdot, MatXX& J,
                              NodeEval& e, VecX& ru, MatXX& Jru) {
  { p.dims() } -> std::convertible_to<OcpDims>;
  /// xdot = F(x, u); with J != nullptr also J = [dF/dx dF/du] (nx x (nx + nu)).
  { p.dynamics(x, u, xdot, &J) } -> std::same_as<bool>;
  /// Cost terms and constraints at node s (0..steps) of interval k with control u. The last
  /// argument says whether the derivatives (Jr, g, H, Jh) are needed; without it a problem may
  /// leave them as they were (the solver's merit reads r, c, h and the bounds only).
  { p.node(0, 0, x, u, e, true) } -> std::same_as<bool>;
  /// Terminal cost terms and constraints at x_N (columns of u in e are zero; the smooth
  /// term must be linear in x_N); the last argument as for node().
  { p.terminal(x, e, true) } -> std::same_as<bool>;
  /// Control residuals of interval k.
  { p.controlResidual(0, u, ru, Jru) } -> std::same_as<bool>;
  /// x_0 from the measurement (its Jacobian is E0 = embedJacobian()).
  p.embed(x, xdot);
  /// Whether a state is inside the problem's domain (e.g. the tube's Q positive definite).
  { p.stateValid(x) } -> std::same_as<bool>;
  /// Control bounds of interval k.
  { p.ulo(0) } -> std::convertible_to<const VecX&>;
  { p.uhi(0) } -> std::convertible_to<const VecX&>;
};

}  // namespace tubempc
