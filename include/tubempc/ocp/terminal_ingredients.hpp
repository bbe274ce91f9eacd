// Terminal ingredients for the tube OCP (method 8.4), computed once at set-up from any model
// linearised at its equilibrium (x_ref, u_ref):
//   - the LQR cost-to-go P_T of the centre: A^T P + P A - P G R^-1 G^T P + Q = 0;
//   - a backup tail in linear form: from the terminal tube E(q(T), Q(T)), the constant backup
//     input u_b drives the linearised centre d' = A d + G (u_b - u_ref), d = x - x_ref, and
//     every state constraint must keep C_i^T x(t_j) + sqrt(C_i^T Q(T) C_i) <= c_i - margin at
//     the tail instants t_j. x(t_j) = x_ref + Phi(t_j) (q(T) - x_ref) + psi(t_j) is affine in
//     q(T), so each instant gives one row  a^T q(T) + sqrt(C_i^T Q(T) C_i) <= b.
// Set-up code: allocates, throws InvalidInput on failure.
#pragma once
#include <cmath>
#include <string>

#include "tubempc/core/error.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/tube/riccati.hpp"

namespace tubempc {

/// Rows a_r^T q + sqrt(C_r^T Q C_r) <= b_r (columns of A and C are the rows' vectors).
struct TubeTailRows {
  MatXX A, C;
  VecX b;
  int count() const { return static_cast<int>(b.size()); }
};

/// The equilibrium residual |f(x_ref, q_w) + G(x_ref) u_ref| must vanish for a linearisation there
/// to describe a steady state.
template <InputAffineModel M>
void requireEquilibrium(const M& m, const VecX& xref, const VecX& uref, const char* who) {
  Vec<M::nx> xd;
  evalRhs(m, Vec<M::nx>(xref), Vec<M::nu>(uref), m.system().W.q, xd);
  if (!(xd.norm() <= 1e-9 * (1.0 + xref.norm())))
    throw InvalidInput(std::string(who) + ": (x_ref, u_ref) is not an equilibrium (|x'| = " +
                       std::to_string(xd.norm()) + ")");
}

/// The LQR cost-to-go at the equilibrium with weights Q (state) and R (input).
template <InputAffineModel M>
MatXX lqrTerminalWeight(const M& m, const VecX& xref, const VecX& uref, const MatXX& Q,
                        const MatXX& R) {
  requireEquilibrium(m, xref, uref, "terminal LQR");
  Mat<M::nx, M::nx> A;
  Mat<M::nx, M::nw> B;
  Mat<M::nx, M::nu> G;
  linearizeField(m, Vec<M::nx>(xref), Vec<M::nu>(uref), m.system().W.q, A, B, G);
  const CareResult r = solveCare(A, G, Q, R);
  if (r.status != CareStatus::Ok)
    throw InvalidInput(std::string("terminal LQR: the Riccati equation failed (") +
                       to_string(r.status) + ")");
  return r.P;
}

/// The backup-tail rows for the model's state constraints at `points` instants evenly spaced
/// in (0, horizon], with the exact flow of the linearisation (RK4 at 1 ms, exact for the
/// quadrotor's polynomial-free linear flow to ~1e-12).
template <InputAffineModel M>
TubeTailRows brakingTail(const M& m, const VecX& xref, const VecX& uref, const VecX& ub,
                         double horizon, int points, double margin) {
  constexpr int n = M::nx;
  requireEquilibrium(m, xref, uref, "braking tail");
  if (ub.size() != M::nu || !ub.allFinite())
    throw InvalidInput("braking tail: the backup input must have nu finite entries");
  if (!(horizon > 0) || points < 1)
    throw InvalidInput("braking tail: need horizon > 0, points >= 1");
  const auto& sys = m.system();
  for (int i = 0; i < M::nu; ++i)
    if (ub(i) < sys.U.lo(i) || ub(i) > sys.U.hi(i))
      throw InvalidInput("braking tail: the backup input is outside the input box");
  Mat<n, n> A;
  Mat<n, M::nw> B;
  Mat<n, M::nu> G;
  linearizeField(m, Vec<n>(xref), Vec<M::nu>(uref), sys.W.q, A, B, G);
  const Vec<n> forcing = G * (Vec<M::nu>(ub) - Vec<M::nu>(uref));
  // Integrate [Phi psi]' = A [Phi psi] + [0 forcing].
  using Aug = Eigen::Matrix<double, M::nx, M::nx + 1>;
  Aug S = Aug::Zero();
  S.template leftCols<n>().setIdentity();
  Aug F = Aug::Zero();
  F.col(n) = forcing;
  const int nc = sys.X.count();
  TubeTailRows rows;
  rows.A.resize(n, nc * points);
  rows.C.resize(n, nc * points);
  rows.b.resize(nc * points);
  const double dtj = horizon / points;
  const int sub = std::max(1, static_cast<int>(std::ceil(dtj / 1e-3)));
  const double h = dtj / sub;
  for (int j = 0; j < points; ++j) {
    for (int s = 0; s < sub; ++s) {
      const Aug k1 = A * S + F;
      const Aug k2 = A * (S + 0.5 * h * k1) + F;
      const Aug k3 = A * (S + 0.5 * h * k2) + F;
      const Aug k4 = A * (S + h * k3) + F;
      S += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    const Mat<n, n> Phi = S.template leftCols<n>();
    const Vec<n> psi = S.col(n);
    for (int i = 0; i < nc; ++i) {
      const int r = j * nc + i;
      const Vec<n> Ci = sys.X.C.col(i);
      const Vec<n> a = Phi.transpose() * Ci;
      rows.A.col(r) = a;
      rows.C.col(r) = Ci;
      rows.b(r) = sys.X.c(i) - margin - Ci.dot(Vec<n>(xref) + psi) + a.dot(Vec<n>(xref));
    }
  }
  return rows;
}

}  // namespace tubempc
