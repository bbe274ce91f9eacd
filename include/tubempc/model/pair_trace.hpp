// A structural second-order tracer (value-independent): which inputs each quantity of a
// generic computation depends on, and which pairs of inputs may have a nonzero second
// derivative. The automatic bounder (tube/auto_bounder.hpp) finds its nonlinear pairs with it,
// the structured linearisation (model/linearization.hpp) its constant Jacobian entries.
#pragma once
#include <Eigen/Core>
#include <bitset>
#include <cmath>
#include <type_traits>

namespace tubempc {
namespace trace_detail {

/// Structural second-order tracer over N inputs: d, the inputs a quantity depends on; p (N x N
/// bits, symmetric), the pairs (j, k) whose second derivative may be nonzero. Value-independent:
/// a superset of the nonzero pattern of the Hessian at every point, for branch-free code.
template <int N>
struct PairTrace {
  double v = 0;
  std::bitset<N> d;
  std::bitset<N * N> p;

  PairTrace() = default;
  template <class S, class = std::enable_if_t<std::is_arithmetic_v<S>>>
  PairTrace(S x) : v(static_cast<double>(x)) {}  // NOLINT(google-explicit-constructor)

  static PairTrace variable(double x, int i) {
    PairTrace r(x);
    r.d.set(i);
    return r;
  }
  bool pair(int j, int k) const { return p.test(j * N + k); }
  void addOuter(const std::bitset<N>& a, const std::bitset<N>& b) {
    if (a.none() || b.none()) return;
    for (int i = 0; i < N; ++i)
      if (a.test(i))
        for (int j = 0; j < N; ++j)
          if (b.test(j)) {
            p.set(i * N + j);
            p.set(j * N + i);
          }
  }

  PairTrace& operator+=(const PairTrace& b) {
    v += b.v;
    d |= b.d;
    p |= b.p;
    return *this;
  }
  PairTrace& operator-=(const PairTrace& b) {
    v -= b.v;
    d |= b.d;
    p |= b.p;
    return *this;
  }
  // (ab)'' = a'' b + a' b'^T + b' a'^T + a b''.
  PairTrace& operator*=(const PairTrace& b) {
    p |= b.p;
    addOuter(d, b.d);
    d |= b.d;
    v *= b.v;
    return *this;
  }
  // a / b = a (1/b), (1/b)'' = 2 b' b'^T / b^3 - b'' / b^2.
  PairTrace& operator/=(const PairTrace& b) {
    PairTrace inv = b;
    inv.addOuter(b.d, b.d);
    inv.v = 1.0 / b.v;
    return *this *= inv;
  }
};

#define TUBEMPC_PAIR_BINARY(op, opassign)                                      \
  template <int N>                                                             \
  PairTrace<N> operator op(PairTrace<N> a, const PairTrace<N>& b) {            \
    return a opassign b;                                                       \
  }                                                                            \
  template <int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  PairTrace<N> operator op(PairTrace<N> a, const S& b) {                       \
    return a opassign PairTrace<N>(b);                                         \
  }                                                                            \
  template <int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  PairTrace<N> operator op(const S& a, const PairTrace<N>& b) {                \
    return PairTrace<N>(a) opassign b;                                         \
  }
TUBEMPC_PAIR_BINARY(+, +=)
TUBEMPC_PAIR_BINARY(-, -=)
TUBEMPC_PAIR_BINARY(*, *=)
TUBEMPC_PAIR_BINARY(/, /=)
#undef TUBEMPC_PAIR_BINARY

template <int N>
PairTrace<N> operator-(PairTrace<N> a) {
  a.v = -a.v;
  return a;
}
template <int N>
PairTrace<N> operator+(const PairTrace<N>& a) {
  return a;
}

// A smooth nonlinear function of a: (g(a))'' = g'' a' a'^T + g' a''.
template <int N>
PairTrace<N> nonlinear(const PairTrace<N>& a, double value) {
  PairTrace<N> r = a;
  r.v = value;
  r.addOuter(a.d, a.d);
  return r;
}
template <int N>
PairTrace<N> sin(const PairTrace<N>& a) {
  return nonlinear(a, std::sin(a.v));
}
template <int N>
PairTrace<N> cos(const PairTrace<N>& a) {
  return nonlinear(a, std::cos(a.v));
}
template <int N>
PairTrace<N> tan(const PairTrace<N>& a) {
  return nonlinear(a, std::tan(a.v));
}
template <int N>
PairTrace<N> exp(const PairTrace<N>& a) {
  return nonlinear(a, std::exp(a.v));
}
template <int N>
PairTrace<N> log(const PairTrace<N>& a) {
  return nonlinear(a, std::log(a.v));
}
template <int N>
PairTrace<N> sqrt(const PairTrace<N>& a) {
  return nonlinear(a, std::sqrt(a.v));
}
template <int N>
PairTrace<N> pow(const PairTrace<N>& a, double e) {
  return nonlinear(a, std::pow(a.v, e));
}
template <int N>
PairTrace<N> atan(const PairTrace<N>& a) {
  return nonlinear(a, std::atan(a.v));
}
template <int N>
PairTrace<N> tanh(const PairTrace<N>& a) {
  return nonlinear(a, std::tanh(a.v));
}

}  // namespace trace_detail
}  // namespace tubempc

namespace Eigen {
template <int N>
struct NumTraits<tubempc::trace_detail::PairTrace<N>> : NumTraits<double> {
  using Real = tubempc::trace_detail::PairTrace<N>;
  using NonInteger = tubempc::trace_detail::PairTrace<N>;
  using Nested = tubempc::trace_detail::PairTrace<N>;
  using Literal = tubempc::trace_detail::PairTrace<N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 3,
    AddCost = 3,
    MulCost = 3
  };
};
}  // namespace Eigen
