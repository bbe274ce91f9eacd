// A forced Van der Pol oscillator, input-affine with additive disturbances:
//   x1' = x2 + w1
//   x2' = mu (1 - x1^2) x2 - x1 + u + w2
//   state x: x1 = position [-], x2 = velocity [1/s]
//   input u: u1 = the forcing, entering x2' linearly (constant G = [0; 1])
//   disturbance w: w1, w2, an ellipsoid W = E(0, diag(w_1^2, w_2^2))
// Constraints: |u| <= u_max, |x2| <= v_max (two polytope rows).
// The origin is an equilibrium with u = 0 (open-loop unstable for mu > 0).
// Written by an engineer new to tubempc who followed docs/tutorial.md literally (2026-12-19);
// it stays as the tutorial's test: the every-model tests cover it from its folder alone.
#pragma once
#include <cmath>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

struct VanDerPolParams {
  double mu = 1.0;    ///< nonlinear damping
  double uMax = 3.0;  ///< |u| <= uMax
  double vMax = 1.0;  ///< |x2| <= vMax
  double w1 = 0.01;   ///< W semi-axis on x1'
  double w2 = 0.05;   ///< W semi-axis on x2'
};

class VanDerPol {
 public:
  static constexpr int nx = 2, nu = 1, nw = 2;
  static constexpr const char* kName = "vanderpol";

  explicit VanDerPol(const VanDerPolParams& p = {}) : p_(p) {
    if (!std::isfinite(p.mu)) throw InvalidInput("vanderpol: mu must be finite");
    for (double v : {p.uMax, p.vMax, p.w1, p.w2})
      if (!(std::isfinite(v) && v > 0))
        throw InvalidInput("vanderpol: u_max, v_max, w_1, w_2 must be > 0");
    sys_.G.setZero();
    sys_.G(1, 0) = 1.0;
    sys_.U.lo = Vec<nu>::Constant(-p.uMax);
    sys_.U.hi = Vec<nu>::Constant(p.uMax);
    // C^T x <= c with C nx x nc: one COLUMN per constraint.
    sys_.X.C = MatX<nx>::Zero(nx, 2);
    sys_.X.c = VecX::Constant(2, p.vMax);
    sys_.X.C(1, 0) = 1.0;   //  x2 <= vMax
    sys_.X.C(1, 1) = -1.0;  // -x2 <= vMax
    sys_.W.q.setZero();
    sys_.W.Q = Vec<nw>(p.w1 * p.w1, p.w2 * p.w2).asDiagonal();
    validate(sys_, kName);
  }

  /// f(x, w): everything but the forcing term G u, generic in the scalar type.
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    out(0) = x(1) + w(0);
    out(1) = p_.mu * (1.0 - x(0) * x(0)) * x(1) - x(0) + w(1);
  }

  const SystemData<nx, nu, nw>& system() const { return sys_; }
  const VanDerPolParams& params() const { return p_; }

 private:
  VanDerPolParams p_;
  SystemData<nx, nu, nw> sys_;
};

static_assert(InputAffineModel<VanDerPol>);

}  // namespace tubempc
