// The input that holds a state at rest, u_ref with f(x, q_w) + G(x) u_ref = 0 (method section 3):
// the least-squares solution of G(x) u = -f(x, q_w), exact where x is an equilibrium. A model may
// give a closed form as `equilibriumInput(x)` (the quadrotor's hover input); it is used then.
#pragma once
#include <concepts>

#include "tubempc/model/system.hpp"

namespace tubempc {

template <InputAffineModel M>
Vec<M::nu> equilibriumInput(const M& m, const Vec<M::nx>& x) {
  if constexpr (requires {
                  { m.equilibriumInput(x) } -> std::convertible_to<Vec<M::nu>>;
                }) {
    return m.equilibriumInput(x);
  } else {
    Vec<M::nx> fx;
    m.template f<double>(x, m.system().W.q, fx);
    Mat<M::nx, M::nu> G;
    inputGain<M, double>(m, x, G);
    return G.colPivHouseholderQr().solve(-fx);
  }
}

/// |f(x, q_w) + G u|: zero at an equilibrium.
template <InputAffineModel M>
double equilibriumResidual(const M& m, const Vec<M::nx>& x, const Vec<M::nu>& u) {
  Vec<M::nx> xd;
  fieldRhs<M, double>(m, x, u, m.system().W.q, xd);
  return xd.norm();
}

}  // namespace tubempc
