// Classical fixed-step Runge-Kutta 4 for x' = F(x) (controls held constant by the caller).
// The right-hand side reports failure (e.g. a bounder outside its domain) by returning
// false; the step then fails and says so.
#pragma once
#include "tubempc/core/simd.hpp"
#include "tubempc/core/types.hpp"

namespace tubempc {

/// One RK4 step of length h from x into xnext (may alias x; unchanged when the step fails).
/// F(x, xdot) -> bool. xnext = x + h/6 (k1 + 2 k2 + 2 k3 + k4), the stage sum accumulated in
/// that order as the stages come (one stage derivative and one stage state live at a time).
/// Each stage's sums in one pass of simd::rk4Stage (AVX2 where the CPU has it, bitwise the
/// plain loops: Eigen's expressions made a pass and a copy each, more than the arithmetic on
/// the tube's 65 states).
template <int N, class F>
bool rk4Step(const F& rhs, const Vec<N>& x, double h, Vec<N>& xnext) {
  Vec<N> k, sum, xs;
  const double h2 = 0.5 * h, h6 = h / 6.0;
  // Stages 0 to 2 only read their X (rk4Stage writes X at stage 3 alone).
  double* x0 = const_cast<double*>(x.data());
  if (!rhs(x, k)) return false;
  simd::rk4Stage(0, N, k.data(), sum.data(), x0, h2, h6, xs.data());
  if (!rhs(xs, k)) return false;
  simd::rk4Stage(1, N, k.data(), sum.data(), x0, h2, h6, xs.data());
  if (!rhs(xs, k)) return false;
  simd::rk4Stage(2, N, k.data(), sum.data(), x0, h, h6, xs.data());
  if (!rhs(xs, k)) return false;
  if (&xnext != &x) xnext = x;
  simd::rk4Stage(3, N, k.data(), sum.data(), xnext.data(), h, h6, nullptr);
  return true;
}

}  // namespace tubempc
