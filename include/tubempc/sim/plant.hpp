// The true plant x' = f(x, w) + G u, advanced by one RK4 step with u and w held (the
// zero-order hold of the low level). No allocation.
#pragma once
#include "tubempc/integrator/rk4.hpp"
#include "tubempc/model/derivatives.hpp"

namespace tubempc {

template <InputAffineModel M>
void plantStep(const M& m, Vec<M::nx>& x, const Vec<M::nu>& u, const Vec<M::nw>& w, double h) {
  const auto F = [&](const Vec<M::nx>& xx, Vec<M::nx>& xd) {
    evalRhs(m, xx, u, w, xd);
    return true;
  };
  rk4Step<M::nx>(F, x, h, x);
}

}  // namespace tubempc
