// The semidefinite program of the robust invariant terminal set (method section 3,
// docs/invariant.md) for fixed (lambda, kappa) and a fixed bound Omega_bar on Omega: find
// (Q, Y = K Q) that minimise trace(W Q) subject to
//   A Q + Q A^T - G Y - Y^T G^T + s Q + M0 <= -margin I      (Phi <= 0, s = 1/lambda + 1/kappa,
//                                                            M0 = lambda B Q_w B^T + kappa
//                                                            Omega_bar)
//   [ r_i^2  Y_i ; Y_i^T  Q ] >= 0          for every input i (sqrt(K_i Q K_i^T) <= r_i, Schur)
//   C_j^T Q C_j <= d_j^2                    for every state constraint (10) at the centre
//   Q(k, k) <= D_k^2                        for the components Omega_bar was evaluated on.
// With a shape S it instead maximises t subject to the same and Q >= t S (t <= tMax): the
// largest scaled copy of S the conditions admit (docs/invariant.md, "The reachable set").
// Linear in (Q, Y): an LMI solved by DSDP (libdsdp-dev). Set-up code: allocates.
#pragma once
#include <vector>

#include "tubempc/core/types.hpp"

namespace tubempc {

struct InvariantLmi {
  MatXX A, G, M0;  ///< nx x nx, nx x nu, nx x nx
  double s = 0;    ///< 1/lambda + 1/kappa
  double margin = 0;
  VecX r;                      ///< nu input radii (> 0)
  MatXX C;                     ///< nx x nc state-constraint normals
  VecX d;                      ///< nc distances c_j - C_j^T x_ref (> 0)
  std::vector<int> diagIndex;  ///< components k with Q(k, k) <= diagBound_k
  VecX diagBound;              ///< D_k^2
  MatXX W;                     ///< objective weight (symmetric, positive semidefinite); empty: I
  MatXX S;                     ///< non-empty (positive definite): maximise t with Q >= t S
  double tMax = 1e6;           ///< cap on t (directions the conditions leave unbounded)
};

enum class LmiStatus { Ok, Infeasible, SolverFailed, Unavailable };

inline const char* to_string(LmiStatus s) {
  switch (s) {
    case LmiStatus::Ok:
      return "ok";
    case LmiStatus::Infeasible:
      return "infeasible";
    case LmiStatus::SolverFailed:
      return "SDP solver failed";
    case LmiStatus::Unavailable:
      return "built without an SDP solver (libdsdp-dev)";
  }
  return "?";
}

struct LmiSolution {
  LmiStatus status = LmiStatus::SolverFailed;
  MatXX Q, Y;    ///< Q (nx x nx, symmetric), Y = K Q (nu x nx)
  double t = 0;  ///< with a shape S: the scale reached
  int iterations = 0;
};

/// True when this build links an SDP solver.
bool haveSdpSolver();

/// Solves the LMI. Never throws for infeasible or ill-conditioned data: that is a status. The
/// solver's answer is not trusted: callers check the result in double precision
/// (checkInvariantSet in invariant_set.hpp).
LmiSolution solveInvariantLmi(const InvariantLmi& p);

}  // namespace tubempc
