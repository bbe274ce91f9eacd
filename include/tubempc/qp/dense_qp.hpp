// Dense convex QP data, options, statuses and solution for DenseQpSolver (qp_solver.hpp):
//
//   minimise 1/2 x^T H x + g^T x   subject to   lb <= x <= ub,   lbA <= A x <= ubA.
//
// H is nv x nv symmetric positive definite (only its upper triangle is read), A is nc x nv.
// Bounds may be +-infinity (that side is absent); lb(i) == ub(i) or lbA(j) == ubA(j) makes
// an equality. See docs/qp.md for the algorithm and the conventions below.
//
// Multiplier sign convention (the same for bounds and general constraints):
//
//   H x + g + yBound + A^T yConstr = 0,
//   y_i < 0  <=>  the lower side of constraint i is active,
//   y_i > 0  <=>  the upper side of constraint i is active,
//   y_i = 0  for inactive constraints; equalities may have either sign.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "tubempc/core/types.hpp"

namespace tubempc {

/// Problem data, sized once at construction (the solver never resizes it).
struct DenseQp {
  DenseQp(int nv, int nc)
      : H(MatXX::Zero(nv, nv)),
        g(VecX::Zero(nv)),
        lb(VecX::Constant(nv, -INFINITY)),
        ub(VecX::Constant(nv, INFINITY)),
        A(MatXX::Zero(nc, nv)),
        lbA(VecX::Constant(nc, -INFINITY)),
        ubA(VecX::Constant(nc, INFINITY)) {}

  int nv() const { return static_cast<int>(g.size()); }
  int nc() const { return static_cast<int>(lbA.size()); }

  MatXX H;   ///< nv x nv Hessian, symmetric positive definite; upper triangle is read
  VecX g;    ///< nv gradient
  VecX lb;   ///< nv lower bounds on x (-inf: none)
  VecX ub;   ///< nv upper bounds on x (+inf: none)
  MatXX A;   ///< nc x nv general constraint matrix
  VecX lbA;  ///< nc lower bounds on A x (-inf: none)
  VecX ubA;  ///< nc upper bounds on A x (+inf: none)
};

/// Solver settings. Tolerances are relative to the problem scale as stated per field.
struct QpOptions {
  int maxIterations = 1000;      ///< add + drop steps per solve before IterationLimit
  bool warmStart = true;         ///< start from the active set of the last Optimal solve
  double primalTol = 1e-9;       ///< row k violated if its violation > tol (|a_k| + |bound_k|)
  double dependenceTol = 1e-10;  ///< normal treated as dependent if |J2^T n| <= tol |J^T n|
  double pdTol = 1e-14;          ///< Cholesky pivot must exceed pdTol * max diag(H)
  int refinementSteps = 2;       ///< iterative-refinement sweeps on the final KKT system
  double acceptTol = 1e-6;       ///< scaled KKT residual above which the result is rejected
  bool checkFinite = true;       ///< scan the input for NaN / inf entries (O(nv^2 + nc nv))
  bool exploitStructure = true;  ///< factorise only H's coupled block (false: always dense)
};

enum class QpStatus : std::uint8_t {
  Optimal,         ///< KKT conditions hold to the tolerances; x, y and the active set valid
  Infeasible,      ///< the constraints admit no point (dual unbounded); x is not meaningful
  IterationLimit,  ///< maxIterations reached; x is the last (infeasible) dual iterate
  InvalidInput,    ///< NaN/inf in H, g or A, NaN bound, wrong sizes, or H not positive definite
  NumericalError,  ///< finished but the final KKT check failed (acceptTol); do not use x
};

const char* to_string(QpStatus s);

/// Result of DenseQpSolver::prepare() (docs/qp.md, "Preparation and feedback").
enum class QpPrepareStatus : std::uint8_t {
  Ready,         ///< the next solve() of this qp starts from the prepared factor
  InvalidInput,  ///< wrong sizes, NaN/inf in H or A, or H not positive definite
};

const char* to_string(QpPrepareStatus s);

/// Which side of a constraint is in the final (or warm-start) active set.
enum class ActiveSide : std::int8_t {
  Inactive = 0,
  Lower = 1,     ///< a^T x = lower bound, multiplier <= 0
  Upper = 2,     ///< a^T x = upper bound, multiplier >= 0
  Equality = 3,  ///< lower == upper; listed even when linearly redundant (multiplier 0)
};

/// Statistics and final KKT residuals (infinity norms, unscaled) of the last solve.
struct QpInfo {
  QpStatus status = QpStatus::InvalidInput;  ///< same value that solve() returned
  int iterations = 0;                        ///< dual active-set steps (constraint adds + drops)
  int activeCount = 0;                       ///< constraints in the final working set
  int warmStartCount = 0;      ///< inequalities taken from the warm-start set (0: cold)
  bool prepared = false;       ///< started from the factor of DenseQpSolver::prepare()
  double stationarity = 0;     ///< |H x + g + yBound + A^T yConstr|
  double primalResidual = 0;   ///< largest bound / constraint violation
  double dualResidual = 0;     ///< largest multiplier of the wrong sign
  double complementarity = 0;  ///< largest |y_i| * distance of row i to its active bound
};

/// Solution storage, sized once. Filled by DenseQpSolver::solve().
struct QpSolution {
  QpSolution(int nv, int nc)
      : x(VecX::Zero(nv)),
        yBound(VecX::Zero(nv)),
        yConstr(VecX::Zero(nc)),
        boundSet(nv, ActiveSide::Inactive),
        constrSet(nc, ActiveSide::Inactive) {}

  VecX x;                             ///< primal solution
  VecX yBound;                        ///< multipliers of lb <= x <= ub (sign: see top)
  VecX yConstr;                       ///< multipliers of lbA <= A x <= ubA
  std::vector<ActiveSide> boundSet;   ///< active set of the bounds
  std::vector<ActiveSide> constrSet;  ///< active set of the general constraints
  QpInfo info;                        ///< copy of the solver's info for this solve
};

}  // namespace tubempc
