// Classical fixed-step Runge-Kutta 4 for x' = F(x) (controls held constant by the caller).
// The right-hand side reports failure (e.g. a bounder outside its domain) by returning
// false; the step then fails and says so.
#pragma once
#include "tubempc/core/types.hpp"

namespace tubempc {

/// One RK4 step of length h from x into xnext (may alias x). F(x, xdot) -> bool.
/// xnext = x + h/6 (k1 + 2 k2 + 2 k3 + k4), the stage sum accumulated in that order as the
/// stages come (one stage derivative and one stage state live at a time).
template <int N, class F>
bool rk4Step(const F& rhs, const Vec<N>& x, double h, Vec<N>& xnext) {
  Vec<N> k, sum, xs;
  const double h2 = 0.5 * h;
  if (!rhs(x, k)) return false;
  sum = k;
  xs = x + h2 * k;
  if (!rhs(xs, k)) return false;
  sum += 2.0 * k;
  xs = x + h2 * k;
  if (!rhs(xs, k)) return false;
  sum += 2.0 * k;
  xs = x + h * k;
  if (!rhs(xs, k)) return false;
  sum += k;
  xnext = x + (h / 6.0) * sum;
  return true;
}

}  // namespace tubempc
