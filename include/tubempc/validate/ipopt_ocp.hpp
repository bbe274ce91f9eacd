// An independent check of the real-time iteration: the discretised NLP of ocp.hpp solved by
// Ipopt (an interior-point method) in single shooting over the stacked controls
// U = (u_0 .. u_{N-1}), x_0 = embed(x_hat) fixed, the states rolled out by the same RK4
// (Rk4Sensitivity, step h = dt / steps) as RtiSolver, so the NLP is exactly the solver's:
//
//   f(U) = sum_k sum_{s<steps} h (1/2 |r|^2 + c)(x_ks, u_k) + sum_k 1/2 |r_u(u_k)|^2
//          + 1/2 |r_T(x_N)|^2 + c_T(x_N)
//   g(U) = ( h(x_ks, u_k) for k = 0..N-1, s = 0..steps ; h_T(x_N) ),  glo <= g(U) <= ghi
//   ulo(k) <= u_k <= uhi(k)
//
// with the constraint rows in RtiSolver's order. Gradient and Jacobian are exact (node
// Jacobians chained with the RK4 sensitivities); the Hessian of the Lagrangian is Ipopt's
// limited-memory quasi-Newton or, optionally, central differences of the exact gradient.
//
// No Ipopt header is included here: a problem is type-erased into an OcpProblemView (which
// refers to the problem, so the problem must outlive it) and the Ipopt TNLP lives in
// src/validate/ipopt_ocp.cpp. Validation code: allocates freely, not real-time safe.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "tubempc/core/types.hpp"
#include "tubempc/ocp/ocp.hpp"

namespace tubempc {

/// A type-erased OcpProblem (the functions of the concept, in the same form).
struct OcpProblemView {
  OcpDims dims;
  std::function<bool(const VecX&, const VecX&, VecX&, MatXX*)> dynamics;
  std::function<bool(int, int, const VecX&, const VecX&, NodeEval&, bool)> node;
  std::function<bool(const VecX&, NodeEval&, bool)> terminal;
  std::function<bool(int, const VecX&, VecX&, MatXX&)> controlResidual;
  std::function<void(const VecX&, VecX&)> embed;
  std::function<bool(const VecX&)> stateValid;
  std::function<VecX(int)> ulo, uhi;
};

/// Views any OcpProblem by reference (p must outlive the view).
template <OcpProblem P>
OcpProblemView makeProblemView(const P& p) {
  OcpProblemView v;
  v.dims = p.dims();
  v.dynamics = [&p](const VecX& x, const VecX& u, VecX& xd, MatXX* J) {
    return p.dynamics(x, u, xd, J);
  };
  v.node = [&p](int k, int s, const VecX& x, const VecX& u, NodeEval& e, bool d) {
    return p.node(k, s, x, u, e, d);
  };
  v.terminal = [&p](const VecX& x, NodeEval& e, bool d) { return p.terminal(x, e, d); };
  v.controlResidual = [&p](int k, const VecX& u, VecX& r, MatXX& J) {
    return p.controlResidual(k, u, r, J);
  };
  v.embed = [&p](const VecX& xm, VecX& x0) { p.embed(xm, x0); };
  v.stateValid = [&p](const VecX& x) { return p.stateValid(x); };
  v.ulo = [&p](int k) { return VecX(p.ulo(k)); };
  v.uhi = [&p](int k) { return VecX(p.uhi(k)); };
  return v;
}

/// The single-shooting NLP of one problem and one measurement, evaluated on the stacked
/// controls U (size N nu). Every evaluation rolls out from embed(xm); false when the
/// dynamics, a node function or stateValid (checked after every RK4 step, as RtiSolver's
/// rollout does) fails.
class ShootingNlp {
 public:
  ShootingNlp(OcpProblemView view, const VecX& xm);

  const OcpDims& dims() const { return d_; }
  int numVariables() const { return nU_; }
  int numConstraints() const { return nc_; }
  /// Constraint row of node s of interval k (first of nh rows); the terminal rows follow
  /// at row nc - nhT.
  int row(int k, int s) const { return (k * (d_.steps + 1) + s) * d_.nh; }
  /// Constraint rows of interval k depend on u_0..u_k only: the first (k + 1) nu columns.
  int rowDependence(int r) const;

  /// Variable bounds lo, hi (size N nu), as the problem gives them (infinite stays infinite).
  void variableBounds(VecX& lo, VecX& hi) const;

  /// One rollout at U: any of f, df/dU, g, dg/dU (nc x N nu, dense) and the constraint
  /// bounds glo, ghi of the node evaluations (nullptr: not wanted).
  bool evaluate(const VecX& U, double* f, VecX* grad, VecX* g, MatXX* jac, VecX* glo = nullptr,
                VecX* ghi = nullptr);
  bool objective(const VecX& U, double& f) { return evaluate(U, &f, nullptr, nullptr, nullptr); }
  bool constraints(const VecX& U, VecX& g) { return evaluate(U, nullptr, nullptr, &g, nullptr); }
  /// Largest violation of the constraint and variable bounds at U (NaN if evaluation fails).
  double maxViolation(const VecX& U);
  /// The shooting nodes x_0..x_N at U.
  bool nodes(const VecX& U, std::vector<VecX>& x);

  static VecX stack(const std::vector<VecX>& u);
  std::vector<VecX> unstack(const VecX& U) const;

 private:
  OcpProblemView v_;
  OcpDims d_;
  VecX x0_;
  int nU_, nc_;
  NodeEval node_, term_;
};

struct IpoptOptions {
  double tol = 1e-10;                    ///< Ipopt's (scaled) tol; dual_inf_tol and compl_inf_tol
                                         ///< (absolute) are set to max(tol, 1e-10)
  double acceptableTol = 1e-8;           ///< acceptable_tol (15 acceptable iterations stop it)
  double constrViolTol = 1e-10;          ///< constr_viol_tol (absolute, unscaled)
  double acceptableObjChangeTol = 1e20;  ///< acceptable_obj_change_tol (Ipopt's default: off)
  double acceptableComplInfTol = 1e-2;   ///< acceptable_compl_inf_tol (Ipopt's default)
  int maxIter = 3000;
  bool exactHessianFd = false;  ///< Hessian of the Lagrangian by central differences of the
                                ///< exact gradients instead of limited-memory BFGS
  double fdStep = 1e-5;         ///< relative step of those differences
  double boundRelaxFactor = 0;  ///< Ipopt's bound_relax_factor (its default 1e-8 lets the
                                ///< solution violate bounds by that much)
  int printLevel = 0;           ///< Ipopt print_level (0: silent)
};

/// For NLPs whose optimum lies in a flat valley (the tube problem: the regularisation gives
/// the 32 tube controls a curvature of only 2e-4): limited-memory BFGS then never drives the
/// scaled dual infeasibility below ~1e-3, so convergence is declared when, for 15 iterations
/// in a row, the objective changes by less than 1e-10 relatively, the iterate is feasible to
/// 1e-8 and complementarity is below 1e-6 (Ipopt reports Solved_To_Acceptable_Level).
inline IpoptOptions stalledObjectiveAcceptance(IpoptOptions o) {
  o.acceptableTol = 1e-2;
  o.acceptableObjChangeTol = 1e-10;
  o.acceptableComplInfTol = 1e-6;
  return o;
}

struct IpoptResult {
  bool ok = false;     ///< Solve_Succeeded or Solved_To_Acceptable_Level
  std::string status;  ///< Ipopt's ApplicationReturnStatus, as text
  int iterations = 0;
  double cost = 0;                    ///< f at the solution, by our own evaluation
  std::vector<VecX> u;                ///< the controls
  std::vector<VecX> x;                ///< the shooting nodes x_0..x_N of those controls
  double maxConstraintViolation = 0;  ///< constraint and variable bounds, unscaled
  VecX lambda;                        ///< constraint multipliers (Ipopt's sign convention)
  VecX zL, zU;                        ///< bound multipliers
  double seconds = 0;                 ///< wall time of the solve
};

/// Solves the NLP from the controls uInit (N entries; projected into the bounds by Ipopt).
/// Returns ok = false with status "Ipopt not available" when built without Ipopt.
IpoptResult solveWithIpopt(const OcpProblemView& view, const VecX& xm,
                           const std::vector<VecX>& uInit, const IpoptOptions& opt = {});

template <OcpProblem P>
IpoptResult solveWithIpopt(const P& p, const VecX& xm, const std::vector<VecX>& uInit,
                           const IpoptOptions& opt = {}) {
  return solveWithIpopt(makeProblemView(p), xm, uInit, opt);
}

/// What Ipopt's callbacks return at U (dense), for testing the bridge itself: objective,
/// gradient, constraints, Jacobian (assembled from the sparse triplets) and the bounds.
struct IpoptCallbackValues {
  bool ok = false;
  double f = 0;
  VecX grad, g, xl, xu, gl, gu;
  MatXX jac;
  MatXX hess;  ///< lower triangle mirrored, only with IpoptOptions::exactHessianFd
};
IpoptCallbackValues evaluateIpoptCallbacks(const OcpProblemView& view, const VecX& xm,
                                           const VecX& U, const IpoptOptions& opt = {},
                                           double objFactor = 1.0, const VecX& lambda = {});

}  // namespace tubempc
