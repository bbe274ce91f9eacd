// Classical fixed-step Runge-Kutta 4 for x' = F(x) (controls held constant by the caller).
// The right-hand side reports failure (e.g. a bounder outside its domain) by returning
// false; the step then fails and says so.
#pragma once
#include "tubempc/core/types.hpp"

namespace tubempc {

/// One RK4 step of length h from x into xnext (may alias x). F(x, xdot) -> bool.
template <int N, class F>
bool rk4Step(const F& rhs, const Vec<N>& x, double h, Vec<N>& xnext) {
  Vec<N> k1, k2, k3, k4;
  if (!rhs(x, k1)) return false;
  if (!rhs((x + 0.5 * h * k1).eval(), k2)) return false;
  if (!rhs((x + 0.5 * h * k2).eval(), k3)) return false;
  if (!rhs((x + h * k3).eval(), k4)) return false;
  xnext = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  return true;
}

}  // namespace tubempc
