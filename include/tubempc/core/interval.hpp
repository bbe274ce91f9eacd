// Interval arithmetic with outward rounding: a scalar type for which a model's generic f
// (model/system.hpp) evaluates to a rigorous enclosure of f over a box. Every operation
// computes its end points in round-to-nearest and then moves them outward by one ulp
// (two for the transcendental functions, whose libm results are within one ulp of the true
// value), so the true range always lies inside the returned interval. Fixed size, no
// allocation, no exceptions: usable on the real-time path (docs/handover.md).
//
// BasicInterval<T> has end points of any scalar type T whose plain value is a double:
// double (`Interval`, used by control/handover.hpp), a forward-mode dual number Dual<double, N>
// (nested or not) or the dependency tracer of tube/tube_jacobian.hpp. The end points are then
// differentiable functions of whatever T carries (tube/auto_bounder.hpp differentiates an
// enclosure with respect to the box it is taken over). The rules for a generic T:
//   - every decision (which product is the smallest, is a pole or an extremum inside, does a
//     divisor contain 0) is made on the plain values, so all scalar types take the same
//     branches at the same point;
//   - outward rounding moves the plain value by whole ulps, adding a constant: the value part
//     is exactly the double result, the derivative part is left unchanged;
//   - an operation whose result is not a finite enclosure (a divisor containing 0, a pole of
//     tan, log or sqrt of a negative range, a non-finite operand) returns whole() = [-inf, inf],
//     which is not valid() and stays invalid through every later operation (no function maps it
//     back to a finite interval): a caller checks valid() once, at the end.
// Exact cases are not rounded: a sum with the point 0, a product with the point 0, 1 or -1.
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <type_traits>

namespace tubempc {

namespace interval_detail {

/// The plain double value of a scalar: itself for arithmetic types, else (recursively) the
/// member `v` (Dual, nested Dual, the Jacobian's Trace).
template <class T>
double value(const T& x) {
  if constexpr (std::is_arithmetic_v<T>)
    return static_cast<double>(x);
  else
    return value(x.v);
}

/// The next double above x (x itself for +inf and NaN). Bit arithmetic: what nextafter does
/// toward +inf, without a libm call. Branch-free (every interval operation calls it twice):
/// x + 0 turns -0 into +0, whose successor is the smallest subnormal like that of +0; the bit
/// pattern then steps away from zero for x > 0 and toward it for x < 0 (sign bit set).
inline double nextUp(double x) {
  const auto i = std::bit_cast<std::int64_t>(x + 0.0);
  const double r = std::bit_cast<double>(i + ((i >> 63) | 1));
  return x < INFINITY ? r : x;
}
inline double nextDown(double x) { return -nextUp(-x); }

/// Sets the plain value of x (the innermost `v`), leaving its derivative parts.
template <class T>
void setValue(T& x, double t) {
  if constexpr (std::is_arithmetic_v<T>)
    x = static_cast<T>(t);
  else
    setValue(x.v, t);
}

/// x with its plain value moved `ulps` doubles up (dir > 0) or down. For a generic T only the
/// value is replaced: adding a constant, the derivative parts are unchanged.
template <class T>
T nudge(const T& x, int ulps, int dir) {
  double t = value(x);
  for (int i = 0; i < ulps; ++i) t = dir > 0 ? nextUp(t) : nextDown(t);
  if constexpr (std::is_same_v<T, double>) {
    return t;
  } else {
    T r = x;
    setValue(r, t);
    return r;
  }
}

}  // namespace interval_detail

template <class T>
struct BasicInterval {
  T lo{}, hi{};

  BasicInterval() = default;
  /// The point interval [v, v] (from anything T is constructible from: double, int, T).
  template <class S, class = std::enable_if_t<std::is_constructible_v<T, const S&>>>
  BasicInterval(const S& v) : lo(v), hi(v) {}  // NOLINT(google-explicit-constructor)
  BasicInterval(const T& l, const T& h) : lo(l), hi(h) {}

  T mid() const { return 0.5 * (lo + hi); }
  T rad() const { return 0.5 * (hi - lo); }
  bool contains(double v) const { return lo_() <= v && v <= hi_(); }
  /// Both ends finite and ordered (an empty or NaN interval is not).
  bool valid() const {  // lo > -inf, hi < inf and lo <= hi: both finite (NaN fails them all)
    return lo_() > -INFINITY && hi_() < INFINITY && lo_() <= hi_();
  }
  /// The point 0 (exactly), for the exact cases of + and *.
  bool isZero() const { return lo_() == 0.0 && hi_() == 0.0; }
  /// A factor that makes a product exact: the point 0, 1 or -1.
  bool isExactFactor() const { return lo_() == hi_() && (lo_() == 0.0 || std::abs(lo_()) == 1.0); }

  BasicInterval& operator+=(const BasicInterval& b) { return *this = *this + b; }
  BasicInterval& operator-=(const BasicInterval& b) { return *this = *this - b; }
  BasicInterval& operator*=(const BasicInterval& b) { return *this = *this * b; }
  BasicInterval& operator/=(const BasicInterval& b) { return *this = *this / b; }

  friend BasicInterval operator+(const BasicInterval& a, const BasicInterval& b) {
    if (a.isZero() || b.isZero()) return {a.lo + b.lo, a.hi + b.hi};
    return out(a.lo + b.lo, a.hi + b.hi, 1);
  }
  friend BasicInterval operator-(const BasicInterval& a, const BasicInterval& b) {
    if (a.isZero() || b.isZero()) return {a.lo - b.hi, a.hi - b.lo};
    return out(a.lo - b.hi, a.hi - b.lo, 1);
  }
  friend BasicInterval operator-(const BasicInterval& a) { return {-a.hi, -a.lo}; }
  friend BasicInterval operator*(const BasicInterval& a, const BasicInterval& b) {
    if (!a.valid() || !b.valid()) return whole();
    if constexpr (std::is_same_v<T, double>) {
      // The same end values as the generic code below, with fewer products for a point. Only a
      // point can be an exact factor, so the general case does not ask.
      double l, h;
      if (b.lo == b.hi || a.lo == a.hi) {
        const double x = a.lo * b.lo, y = b.lo == b.hi ? a.hi * b.lo : a.lo * b.hi;
        l = std::min(x, y);
        h = std::max(x, y);
        if (a.isExactFactor() || b.isExactFactor()) return {l, h};
      } else {
        const double p0 = a.lo * b.lo, p1 = a.lo * b.hi, p2 = a.hi * b.lo, p3 = a.hi * b.hi;
        l = std::min(std::min(p0, p1), std::min(p2, p3));
        h = std::max(std::max(p0, p1), std::max(p2, p3));
      }
      return {interval_detail::nextDown(l), interval_detail::nextUp(h)};
    }
    // Select the extreme products on the values, then form only those two in T.
    const double al = a.lo_(), ah = a.hi_(), bl = b.lo_(), bh = b.hi_();
    const double p[4] = {al * bl, al * bh, ah * bl, ah * bh};
    int imin = 0, imax = 0;
    for (int i = 1; i < 4; ++i) {
      if (p[i] < p[imin]) imin = i;
      if (p[i] > p[imax]) imax = i;
    }
    auto prod = [&](int i) { return (i < 2 ? a.lo : a.hi) * (i % 2 == 0 ? b.lo : b.hi); };
    if (a.isExactFactor() || b.isExactFactor()) return {prod(imin), prod(imax)};
    return out(prod(imin), prod(imax), 1);
  }
  /// Division by an interval that contains 0 gives the whole line (not valid()).
  friend BasicInterval operator/(const BasicInterval& a, const BasicInterval& b) {
    if (!a.valid() || !b.valid() || (b.lo_() <= 0.0 && b.hi_() >= 0.0)) return whole();
    return a * out(T(1.0) / b.hi, T(1.0) / b.lo, 1);
  }
  friend bool operator==(const BasicInterval& a, const BasicInterval& b) {
    return a.lo_() == b.lo_() && a.hi_() == b.hi_();
  }

  static BasicInterval whole() { return {T(-INFINITY), T(INFINITY)}; }
  /// [l, h] moved outward by `ulps` units in the last place.
  static BasicInterval out(const T& l, const T& h, int ulps) {
    return {interval_detail::nudge(l, ulps, -1), interval_detail::nudge(h, ulps, 1)};
  }

 private:
  double lo_() const { return interval_detail::value(lo); }
  double hi_() const { return interval_detail::value(hi); }
};

using Interval = BasicInterval<double>;

template <class T>
bool isfinite(const BasicInterval<T>& a) {
  return a.valid();
}

namespace interval_detail {
template <class T>
const T& minByValue(const T& a, const T& b) {
  return value(b) < value(a) ? b : a;
}
template <class T>
const T& maxByValue(const T& a, const T& b) {
  return value(b) > value(a) ? b : a;
}
}  // namespace interval_detail

/// The smallest interval holding both.
template <class T>
BasicInterval<T> hull(const BasicInterval<T>& a, const BasicInterval<T>& b) {
  return {interval_detail::minByValue(a.lo, b.lo), interval_detail::maxByValue(a.hi, b.hi)};
}

// Monotone functions: the image of the end points, widened for libm's error.
template <class T>
BasicInterval<T> exp(const BasicInterval<T>& a) {
  using std::exp;
  if (!a.valid()) return BasicInterval<T>::whole();
  return BasicInterval<T>::out(exp(a.lo), exp(a.hi), 2);
}
template <class T>
BasicInterval<T> log(const BasicInterval<T>& a) {
  using std::log;
  if (!a.valid() || !(interval_detail::value(a.lo) > 0)) return BasicInterval<T>::whole();
  return BasicInterval<T>::out(log(a.lo), log(a.hi), 2);
}
template <class T>
BasicInterval<T> sqrt(const BasicInterval<T>& a) {
  using std::sqrt;
  if (!a.valid() || interval_detail::value(a.lo) < 0) return BasicInterval<T>::whole();
  // sqrt is correctly rounded (IEEE 754): one ulp. sqrt(0) = 0 exactly.
  BasicInterval<T> r = BasicInterval<T>::out(sqrt(a.lo), sqrt(a.hi), 1);
  if (interval_detail::value(r.lo) < 0.0) r.lo = T(0.0);
  return r;
}
template <class T>
BasicInterval<T> atan(const BasicInterval<T>& a) {
  using std::atan;
  if (!a.valid()) return BasicInterval<T>::whole();
  return BasicInterval<T>::out(atan(a.lo), atan(a.hi), 2);
}
template <class T>
BasicInterval<T> tanh(const BasicInterval<T>& a) {
  using std::tanh;
  if (!a.valid()) return BasicInterval<T>::whole();
  return BasicInterval<T>::out(tanh(a.lo), tanh(a.hi), 2);
}
/// tan is increasing between its poles; an interval reaching a pole gives the whole line.
template <class T>
BasicInterval<T> tan(const BasicInterval<T>& a) {
  using std::tan;
  if (!a.valid()) return BasicInterval<T>::whole();
  const double lo = interval_detail::value(a.lo), hi = interval_detail::value(a.hi);
  const double k = std::floor((lo + std::numbers::pi / 2) / std::numbers::pi);
  const double pole = (k + 0.5) * std::numbers::pi;  // the first pole above a.lo
  if (!(hi < pole - 1e-12) || hi - lo >= std::numbers::pi) return BasicInterval<T>::whole();
  return BasicInterval<T>::out(tan(a.lo), tan(a.hi), 2);
}
template <class T>
BasicInterval<T> abs(const BasicInterval<T>& a) {
  if (!a.valid()) return BasicInterval<T>::whole();
  if (interval_detail::value(a.lo) >= 0) return a;
  if (interval_detail::value(a.hi) <= 0) return -a;
  return {T(0.0), interval_detail::maxByValue(T(-a.lo), a.hi)};
}
template <class T>
BasicInterval<T> square(const BasicInterval<T>& a) {
  const BasicInterval<T> m = abs(a);
  if (!m.valid()) return m;
  BasicInterval<T> r = BasicInterval<T>::out(m.lo * m.lo, m.hi * m.hi, 1);
  if (interval_detail::value(r.lo) < 0.0) r.lo = T(0.0);
  return r;
}
/// a^p. Integer p: exact monotonicity on each side of 0 (a negative p needs 0 outside a);
/// other p: a >= 0 (a > 0 for p < 0). libm's pow is within one ulp: widened by two.
template <class T>
BasicInterval<T> pow(const BasicInterval<T>& a, double p) {
  using std::pow;
  using BI = BasicInterval<T>;
  if (!a.valid() || !std::isfinite(p)) return BI::whole();
  const double lo = interval_detail::value(a.lo), hi = interval_detail::value(a.hi);
  if (p == 0.0) return BI(T(1.0));
  if (p < 0.0) {
    if (lo <= 0.0 && hi >= 0.0) return BI::whole();
    return BI(T(1.0)) / pow(a, -p);
  }
  if (p == std::floor(p)) {
    const bool even = std::fmod(p, 2.0) == 0.0;
    if (even && !(lo >= 0.0)) {  // decreasing on (-inf, 0], increasing on [0, inf)
      const BI m = abs(a);
      BI r = BI::out(pow(m.lo, p), pow(m.hi, p), 2);
      if (interval_detail::value(r.lo) < 0.0) r.lo = T(0.0);
      return r;
    }
    return BI::out(pow(a.lo, p), pow(a.hi, p), 2);  // odd: increasing; even and a >= 0
  }
  if (lo < 0.0) return BI::whole();
  BI r = BI::out(pow(a.lo, p), pow(a.hi, p), 2);
  if (interval_detail::value(r.lo) < 0.0) r.lo = T(0.0);
  return r;
}
/// sin: the end values, plus +-1 where a maximum (pi/2 + 2 k pi) or minimum lies inside.
template <class T>
BasicInterval<T> sin(const BasicInterval<T>& a) {
  using std::sin;
  using BI = BasicInterval<T>;
  if (!a.valid()) return BI::whole();
  const double lo = interval_detail::value(a.lo), hi = interval_detail::value(a.hi);
  if (!(hi - lo < 2 * std::numbers::pi)) return {T(-1.0), T(1.0)};
  const T s0 = sin(a.lo), s1 = sin(a.hi);
  BI r = BI::out(interval_detail::minByValue(s0, s1), interval_detail::maxByValue(s0, s1), 2);
  constexpr double kMax = std::numbers::pi / 2, kMin = -std::numbers::pi / 2;
  constexpr double kTwoPi = 2 * std::numbers::pi;
  auto hits = [&](double phase) {  // is some phase + 2 k pi inside [lo, hi]?
    const double k = std::ceil((lo - phase) / kTwoPi);
    return phase + kTwoPi * k <= hi;
  };
  // Between two neighbouring extrema neither test can hit (they would compute k = 0 and 1 with
  // both points outside): (-pi/2, pi/2), where sin rises, and (pi/2, 3 pi/2) (cos near 0 is
  // sin there), where it falls, skip the two divisions and ceil calls.
  const bool between = (lo > kMin && hi < kMax) || (lo > kMax && hi < kMin + kTwoPi * 1.0);
  if ((!between && hits(kMax)) || interval_detail::value(r.hi) > 1.0) r.hi = T(1.0);
  if ((!between && hits(kMin)) || interval_detail::value(r.lo) < -1.0) r.lo = T(-1.0);
  return r;
}
/// cos x = sin(x + pi/2), with pi/2 itself widened (it is not a double).
template <class T>
BasicInterval<T> cos(const BasicInterval<T>& a) {
  return sin(a + BasicInterval<T>::out(T(std::numbers::pi / 2), T(std::numbers::pi / 2), 1));
}

}  // namespace tubempc

namespace Eigen {
template <class T>
struct NumTraits<tubempc::BasicInterval<T>> : NumTraits<double> {
  using Real = tubempc::BasicInterval<T>;
  using NonInteger = tubempc::BasicInterval<T>;
  using Nested = tubempc::BasicInterval<T>;
  using Literal = tubempc::BasicInterval<T>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 2,
    AddCost = 4,
    MulCost = 8
  };
};
}  // namespace Eigen
