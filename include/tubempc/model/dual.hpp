// Forward-mode automatic differentiation: a dual number with N fixed derivative
// directions. Nesting (Dual<Dual<double, N>, N>) gives second derivatives. Models write
// their right-hand side once, generic in the scalar type, and tubempc differentiates it.
// Fixed size: no heap allocation, usable on the real-time path.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <type_traits>

namespace tubempc {

template <class T, int N>
struct Dual {
  T v;                 ///< value
  std::array<T, N> d;  ///< derivatives along the N seeded directions

  // Default construction leaves a Dual uninitialised, like a double: Eigen matrices of duals
  // (workspaces written whole before they are read) are then not zeroed first. Value
  // initialisation (Dual{}, T()) still gives zero, every other constructor sets all parts.
  Dual() = default;
  // Implicit from anything the value type accepts (double, int, inner duals): derivatives 0.
  template <class S, class = std::enable_if_t<std::is_constructible_v<T, const S&>>>
  Dual(const S& value) : v(value), d{} {}  // NOLINT(google-explicit-constructor)

  /// The variable number i of N: value x, derivative e_i.
  static Dual variable(const T& x, int i) {
    Dual r(x);
    r.d[i] = T(1);
    return r;
  }

  Dual& operator+=(const Dual& b) {
    v += b.v;
    for (int i = 0; i < N; ++i) d[i] += b.d[i];
    return *this;
  }
  Dual& operator-=(const Dual& b) {
    v -= b.v;
    for (int i = 0; i < N; ++i) d[i] -= b.d[i];
    return *this;
  }
  Dual& operator*=(const Dual& b) {
    for (int i = 0; i < N; ++i) d[i] = d[i] * b.v + v * b.d[i];
    v *= b.v;
    return *this;
  }
  Dual& operator/=(const Dual& b) {
    const T inv = T(1) / b.v;
    v *= inv;
    for (int i = 0; i < N; ++i) d[i] = (d[i] - v * b.d[i]) * inv;
    return *this;
  }
};

static_assert(std::is_trivially_default_constructible_v<Dual<Dual<double, 2>, 2>>);

template <class T>
struct IsDual : std::false_type {};
template <class T, int N>
struct IsDual<Dual<T, N>> : std::true_type {};

/// The plain value of a (possibly nested) dual number.
template <class T>
double valueOf(const T& x) {
  if constexpr (IsDual<T>::value)
    return valueOf(x.v);
  else
    return static_cast<double>(x);
}

// Apply a scalar function with value fx and derivative dfx (chain rule).
template <class T, int N>
Dual<T, N> chain(const Dual<T, N>& a, const T& fx, const T& dfx) {
  Dual<T, N> r(fx);
  for (int i = 0; i < N; ++i) r.d[i] = dfx * a.d[i];
  return r;
}

// Mixed operands: anything the value type is constructible from (double, inner duals).
template <class T, int N, class S>
inline constexpr bool kDualOperand =
    !std::is_same_v<S, Dual<T, N>> && std::is_constructible_v<T, const S&>;

#define TUBEMPC_DUAL_BINARY(op, opassign)                                             \
  template <class T, int N>                                                           \
  Dual<T, N> operator op(Dual<T, N> a, const Dual<T, N>& b) {                         \
    return a opassign b;                                                              \
  }                                                                                   \
  template <class T, int N, class S, class = std::enable_if_t<kDualOperand<T, N, S>>> \
  Dual<T, N> operator op(Dual<T, N> a, const S& b) {                                  \
    return a opassign Dual<T, N>(b);                                                  \
  }                                                                                   \
  template <class T, int N, class S, class = std::enable_if_t<kDualOperand<T, N, S>>> \
  Dual<T, N> operator op(const S& a, const Dual<T, N>& b) {                           \
    return Dual<T, N>(a) opassign b;                                                  \
  }
TUBEMPC_DUAL_BINARY(+, +=)
TUBEMPC_DUAL_BINARY(-, -=)
TUBEMPC_DUAL_BINARY(*, *=)
TUBEMPC_DUAL_BINARY(/, /=)
#undef TUBEMPC_DUAL_BINARY

template <class T, int N>
Dual<T, N> operator-(const Dual<T, N>& a) {
  return chain(a, T(-a.v), T(-1));
}
template <class T, int N>
Dual<T, N> operator+(const Dual<T, N>& a) {
  return a;
}

#define TUBEMPC_DUAL_COMPARE(op)                                                        \
  template <class T, int N>                                                             \
  bool operator op(const Dual<T, N>& a, const Dual<T, N>& b) {                          \
    return valueOf(a) op valueOf(b);                                                    \
  }                                                                                     \
  template <class T, int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  bool operator op(const Dual<T, N>& a, const S& b) {                                   \
    return valueOf(a) op static_cast<double>(b);                                        \
  }                                                                                     \
  template <class T, int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  bool operator op(const S& a, const Dual<T, N>& b) {                                   \
    return static_cast<double>(a) op valueOf(b);                                        \
  }
TUBEMPC_DUAL_COMPARE(<)
TUBEMPC_DUAL_COMPARE(<=)
TUBEMPC_DUAL_COMPARE(>)
TUBEMPC_DUAL_COMPARE(>=)
TUBEMPC_DUAL_COMPARE(==)
TUBEMPC_DUAL_COMPARE(!=)
#undef TUBEMPC_DUAL_COMPARE

// Elementary functions, found by argument-dependent lookup: model code writes
// `using std::tan; tan(x)` and gets the right overload for double and for duals.
template <class T, int N>
Dual<T, N> sin(const Dual<T, N>& a) {
  using std::cos, std::sin;
  return chain(a, T(sin(a.v)), T(cos(a.v)));
}
template <class T, int N>
Dual<T, N> cos(const Dual<T, N>& a) {
  using std::cos, std::sin;
  return chain(a, T(cos(a.v)), T(-sin(a.v)));
}
template <class T, int N>
Dual<T, N> tan(const Dual<T, N>& a) {
  using std::tan;
  const T t = tan(a.v);
  return chain(a, t, T(T(1) + t * t));
}
template <class T, int N>
Dual<T, N> exp(const Dual<T, N>& a) {
  using std::exp;
  const T e = exp(a.v);
  return chain(a, e, e);
}
template <class T, int N>
Dual<T, N> log(const Dual<T, N>& a) {
  using std::log;
  return chain(a, T(log(a.v)), T(T(1) / a.v));
}
template <class T, int N>
Dual<T, N> sqrt(const Dual<T, N>& a) {
  using std::sqrt;
  const T s = sqrt(a.v);
  return chain(a, s, T(T(0.5) / s));
}
template <class T, int N>
Dual<T, N> pow(const Dual<T, N>& a, double p) {
  using std::pow;
  return chain(a, T(pow(a.v, p)), T(p * pow(a.v, p - 1.0)));
}
template <class T, int N>
Dual<T, N> atan(const Dual<T, N>& a) {
  using std::atan;
  return chain(a, T(atan(a.v)), T(T(1) / (T(1) + a.v * a.v)));
}
template <class T, int N>
Dual<T, N> tanh(const Dual<T, N>& a) {
  using std::tanh;
  const T t = tanh(a.v);
  return chain(a, t, T(T(1) - t * t));
}
template <class T, int N>
Dual<T, N> abs(const Dual<T, N>& a) {
  return valueOf(a) < 0.0 ? -a : a;
}
template <class T, int N>
bool isfinite(const Dual<T, N>& a) {
  using std::isfinite;
  if (!isfinite(a.v)) return false;
  for (const T& x : a.d)
    if (!isfinite(x)) return false;
  return true;
}

}  // namespace tubempc

namespace Eigen {
template <class T, int N>
struct NumTraits<tubempc::Dual<T, N>> : NumTraits<double> {
  using Real = tubempc::Dual<T, N>;
  using NonInteger = tubempc::Dual<T, N>;
  using Nested = tubempc::Dual<T, N>;
  using Literal = tubempc::Dual<T, N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = (N + 1) * NumTraits<T>::ReadCost,
    AddCost = (N + 1) * NumTraits<T>::AddCost,
    MulCost = (2 * N + 1) * NumTraits<T>::MulCost
  };
};
}  // namespace Eigen
