// Interval arithmetic with outward rounding: a scalar type for which a model's generic f
// (model/system.hpp) evaluates to a rigorous enclosure of f over a box. Every operation
// computes its end points in round-to-nearest and then moves them outward by one ulp
// (two for the transcendental functions, whose libm results are within one ulp of the true
// value), so the true range always lies inside the returned interval. Fixed size, no
// allocation, no exceptions: usable on the real-time path (docs/handover.md).
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace tubempc {

struct Interval {
  double lo = 0.0, hi = 0.0;

  Interval() = default;
  Interval(double v) : lo(v), hi(v) {}  // NOLINT(google-explicit-constructor)
  Interval(double l, double h) : lo(l), hi(h) {}

  double mid() const { return 0.5 * (lo + hi); }
  double rad() const { return 0.5 * (hi - lo); }
  bool contains(double v) const { return lo <= v && v <= hi; }
  /// Both ends finite and ordered (an empty or NaN interval is not).
  bool valid() const { return std::isfinite(lo) && std::isfinite(hi) && lo <= hi; }

  Interval& operator+=(const Interval& b) { return *this = *this + b; }
  Interval& operator-=(const Interval& b) { return *this = *this - b; }
  Interval& operator*=(const Interval& b) { return *this = *this * b; }
  Interval& operator/=(const Interval& b) { return *this = *this / b; }

  friend Interval operator+(const Interval& a, const Interval& b) {
    return out(a.lo + b.lo, a.hi + b.hi, 1);
  }
  friend Interval operator-(const Interval& a, const Interval& b) {
    return out(a.lo - b.hi, a.hi - b.lo, 1);
  }
  friend Interval operator-(const Interval& a) { return {-a.hi, -a.lo}; }
  friend Interval operator*(const Interval& a, const Interval& b) {
    const double p[4] = {a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi};
    return out(*std::min_element(p, p + 4), *std::max_element(p, p + 4), 1);
  }
  /// Division by an interval that contains 0 gives the whole line.
  friend Interval operator/(const Interval& a, const Interval& b) {
    if (b.lo <= 0.0 && b.hi >= 0.0) return whole();
    return a * out(1.0 / b.hi, 1.0 / b.lo, 1);
  }
  friend bool operator==(const Interval& a, const Interval& b) {
    return a.lo == b.lo && a.hi == b.hi;
  }

  static Interval whole() { return {-INFINITY, INFINITY}; }
  /// [l, h] moved outward by `ulps` units in the last place.
  static Interval out(double l, double h, int ulps) {
    for (int i = 0; i < ulps; ++i) {
      l = std::nextafter(l, -INFINITY);
      h = std::nextafter(h, INFINITY);
    }
    return {l, h};
  }
};

/// The smallest interval holding both.
inline Interval hull(const Interval& a, const Interval& b) {
  return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)};
}

// Monotone functions: the image of the end points, widened for libm's error.
inline Interval exp(const Interval& a) { return Interval::out(std::exp(a.lo), std::exp(a.hi), 2); }
inline Interval log(const Interval& a) {
  if (!(a.lo > 0)) return Interval::whole();
  return Interval::out(std::log(a.lo), std::log(a.hi), 2);
}
inline Interval sqrt(const Interval& a) {
  if (a.lo < 0) return Interval::whole();
  const Interval r = Interval::out(std::sqrt(a.lo), std::sqrt(a.hi), 1);
  return {std::max(r.lo, 0.0), r.hi};
}
inline Interval atan(const Interval& a) {
  return Interval::out(std::atan(a.lo), std::atan(a.hi), 2);
}
inline Interval tanh(const Interval& a) {
  return Interval::out(std::tanh(a.lo), std::tanh(a.hi), 2);
}
/// tan is increasing between its poles; an interval reaching a pole gives the whole line.
inline Interval tan(const Interval& a) {
  const double k = std::floor((a.lo + std::numbers::pi / 2) / std::numbers::pi);
  const double pole = (k + 0.5) * std::numbers::pi;  // the first pole above a.lo
  if (!(a.hi < pole - 1e-12) || a.hi - a.lo >= std::numbers::pi) return Interval::whole();
  return Interval::out(std::tan(a.lo), std::tan(a.hi), 2);
}
inline Interval abs(const Interval& a) {
  if (a.lo >= 0) return a;
  if (a.hi <= 0) return -a;
  return {0.0, std::max(-a.lo, a.hi)};
}
inline Interval square(const Interval& a) {
  const Interval m = abs(a);
  const Interval r = Interval::out(m.lo * m.lo, m.hi * m.hi, 1);
  return {std::max(r.lo, 0.0), r.hi};
}
/// sin: the end values, plus +-1 where a maximum (pi/2 + 2 k pi) or minimum lies inside.
inline Interval sin(const Interval& a) {
  if (!(a.hi - a.lo < 2 * std::numbers::pi)) return {-1.0, 1.0};
  const double s0 = std::sin(a.lo), s1 = std::sin(a.hi);
  Interval r = Interval::out(std::min(s0, s1), std::max(s0, s1), 2);
  auto hits = [&](double phase) {  // is some phase + 2 k pi inside [lo, hi]?
    const double k = std::ceil((a.lo - phase) / (2 * std::numbers::pi));
    return phase + 2 * std::numbers::pi * k <= a.hi;
  };
  if (hits(std::numbers::pi / 2)) r.hi = 1.0;
  if (hits(-std::numbers::pi / 2)) r.lo = -1.0;
  r.lo = std::max(r.lo, -1.0);
  r.hi = std::min(r.hi, 1.0);
  return r;
}
/// cos x = sin(x + pi/2), with pi/2 itself widened (it is not a double).
inline Interval cos(const Interval& a) {
  return sin(a + Interval::out(std::numbers::pi / 2, std::numbers::pi / 2, 1));
}

}  // namespace tubempc

namespace Eigen {
template <>
struct NumTraits<tubempc::Interval> : NumTraits<double> {
  using Real = tubempc::Interval;
  using NonInteger = tubempc::Interval;
  using Nested = tubempc::Interval;
  using Literal = tubempc::Interval;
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
