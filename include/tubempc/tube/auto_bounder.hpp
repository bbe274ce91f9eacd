// An automatic nonlinearity bounder for any InputAffineModel whose f is written generically
// (spec section 2, docs/bounder.md). It needs no hand-derived lemma: it encloses the second
// derivatives of f over the tube's bounding box by interval arithmetic and turns them into a
// rigorous Omega(q, Q).
//
// The bound. With z = (x, w), z0 = (q, q_w), d = z - z0 and H_i the Hessian of f_i, Taylor's
// theorem with the integral remainder gives for the linearisation remainder
//   n_i = f_i(z) - f_i(z0) - A_i (xi - q) - B_i (w - q_w) = int_0^1 (1 - t) d^T H_i(z0 + t d) d dt.
// For (xi, w) in E(q, Q) x E(q_w, Q_w), |d_j| <= r_j = sqrt(Q_jj) (sqrt(Q_w,jj) for w), so
// z0 + t d lies in the box B(t) = z0 + t [-r, r]. Split [0, 1] at 0 = t_0 < ... < t_K = 1: on
// piece p, z0 + t d is in B(t_p), hence
//   n_i in sum_jk d_j d_k Hc_ijk,   Hc_ijk = sum_p w_p [H_ijk over B(t_p)],
//   w_p = int_{t_p-1}^{t_p} (1 - t) dt   (sum_p w_p = 1/2),
// with [H over B] an interval enclosure. d_j^2 lies in [0, r_j^2] and d_j d_k in
// [-r_j r_k, r_j r_k], so |n_i| <= om_i = max(U_i, -L_i),
//   U_i = sum_j max(0, sup Hc_ijj) r_j^2 + sum_{j != k} mag(Hc_ijk) r_j r_k,
//   L_i = sum_j min(0, inf Hc_ijj) r_j^2 - sum_{j != k} mag(Hc_ijk) r_j r_k.
// Componentwise bounds are combined as the spec's [fix] requires: the box |n_i| <= om_i lies
// in the smallest-trace ellipsoid around it, Omega = diag(om_i sum_k om_k) (sum_i om_i^2 /
// Omega_ii = 1), the quadrotor bounder's Trace form. Not diag(om_i^2), which is inscribed.
//
// Why pieces (K = 4 by default, AutoBounderOptions::pieces): with K = 1 the bound is
// 1/2 max|H| r^2 over the whole box, which overestimates the remainder of tan at q = 0 by a
// factor 3 (exact: (tan D - D) ~ D^3 / 3; K = 1: D^2 tan D / cos^2 D ~ D^3). The weight
// (1 - t) puts most of the remainder near the centre, where the boxes B(t) are small: K
// nested boxes recover most of it (factor 1.41 at q = 0 for K = 4, exact as K -> inf) for K
// times the evaluations. docs/bounder.md has the measured figures.
//
// The enclosures. At construction a structural tracer (model/pair_trace.hpp: value-independent,
// rigorous, exact for branch-free f) finds the pairs (j, k) for which some d^2 f_i / dz_j dz_k
// is not identically zero, and for each pair the rows i concerned. The nonlinear directions N
// are the inputs in some pair. A Hessian entry depends only on inputs in N (if H_ijk depended
// on z_l, the third derivative d_l d_j d_k f_i and hence d_l d_k f_i would not vanish), so
// inputs outside N are fixed at the centre value (without derivatives). If N is empty, Omega
// = 0. At run time, for each pair and piece, one evaluation of f with a second-order interval
// jet (IntervalJet below: value, d/dz_j, d/dz_k, d^2/dz_j dz_k, each a BasicInterval<T>, value
// part the box B(t_p) over N, seeds j and k) encloses H_ijk over the box for every row at once
// (core/interval.hpp: outward rounding). Pairs that never share a row are enclosed together
// (AutoBounder::Group): seeding the sums u, v of their inputs gives u^T H_i v, which on each
// member's rows is that member's entry when the structure shows no other pair of those rows
// is seeded (the quadrotor's (x7, x7) and (x8, x8): one evaluation per piece, not two). The
// final sums are in round-to-nearest and inflated by a relative slack that covers their
// rounding errors.
//
// Why a jet and not the nested dual Dual<Dual<BasicInterval<T>, 1>, 1>: the same numbers, but
// Dual turns every constant of f into a full nested dual and multiplies it out (9 interval
// products to scale by g), and carries d/dz_j twice when j = k. The jet skips its structurally
// zero parts, scales by constants directly, uses a^2 (not a * a) for j = k, and encloses tan'',
// 1/x'' and log'' by their monotone or square forms, several times faster (docs/bounder.md).
//
// The scalar type. omega<T> runs with T = double, T = Dual<double, C> and the tube Jacobian's
// dependency tracer (tube/tube_jacobian.hpp): the interval ends are of type T, every branch
// (products' extremes, max, mag, extremum detection in sin/cos) is taken on plain values, so
// the T results are exactly the derivatives of the double function, and its value part is
// bitwise the double result. The bound depends on q_j and Q_jj for the states j in N only. For
// a tracer (DependencyTracer below) omega returns the double values with that dependence
// directly instead of tracing every interval operation.
//
// Kinks. The bound is piecewise smooth, not smooth: it has kinks where a branch switches (the
// extreme product of an interval multiplication, mag and max(U, -L), an extremum of sin/cos
// entering a box, min(0, .) and max(0, .) of a diagonal enclosure), e.g. where a box B(t_p)
// reaches 0 in tan'' = 2 tan (1 + tan^2). Lemma 1 (models/quadrotor/bounder.hpp) has a kink at
// q_j = 0 too. At a kink the derivatives are those of the branch taken (one one-sided
// derivative), the same for every T.
//
// Domain. omega returns false where an enclosure is not finite: a pole of tan or a division
// by an interval containing 0 inside a box, log/sqrt reaching <= 0 (sqrt's derivative), an
// overflow, non-finite q or a negative Q_jj. domainLimits() gives the tube OCP the bounds
// |q_j| + sqrt(Q_jj) <= limit it should impose (user-given, empty by default); for the
// quadrotor, tan's poles at +-pi/2 call for {6, 1.3}, {7, 1.3} as with QuadrotorBounder.
//
// Requirements on the model: f<T> must compile for IntervalJet and PairTrace: only + - * /
// (with doubles too), unary -, sin, cos, tan, exp, log, sqrt, atan, tanh, pow(., double) of
// the scalar, and no comparisons or branches on it (they do not compile).
// State-dependent input gains (method section 11). For a StateInputGain model the remainder is
// that of the closed-loop field F(x, w) = f(x, w) + G(x) (u_x - K (x - q)). It is the remainder
// of fe(x, w, u) = f(x, w) + G(x) u at (q, q_w, u_x) along d = (e, w - q_w, -K e), and the bound
// above uses only |d_j| <= r_j: for the input directions |K_l e| <= sqrt(K_l Q K_l^T) on E(0, Q).
// So the same enclosure over z = (x, w, u), with the inputs' centres u_x and radii
// sqrt((K Q K^T)_ll) given per call (omega(q, Q, ux, K, Omega)), bounds it rigorously; the pairs
// (x_j, u_l) are the derivatives of G. It ignores that the input offset is K e, not independent.
// Fixed size, no allocation and no exceptions in omega().
#pragma once
#include <array>
#include <bitset>
#include <cmath>
#include <concepts>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "tubempc/core/error.hpp"
#include "tubempc/core/interval.hpp"
#include "tubempc/model/dual.hpp"
#include "tubempc/model/pair_trace.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

namespace auto_bounder_detail {

using trace_detail::PairTrace;

/// A second-order forward jet along two seeded inputs z_j, z_k whose parts are intervals with
/// ends of type T: v (the value), a = d/dz_j, b = d/dz_k, ab = d^2/dz_j dz_k, each enclosing the
/// part over the box the inputs range over. Diag (j = k) drops b (it equals a) and uses
/// a^2 >= 0. `m` marks the parts that are not structurally zero (seeded, or reached from a
/// seed); the others are exactly [0, 0] with no T-derivative and are skipped, which makes
/// operations with constants as cheap as on plain intervals.
template <class T, bool Diag>
struct IntervalJet {
  using I = BasicInterval<T>;
  static constexpr unsigned kA = 1, kB = 2, kAB = 4;
  I v, a, b, ab;
  unsigned m = 0;

  IntervalJet() = default;
  template <class S, class = std::enable_if_t<std::is_arithmetic_v<S>>>
  IntervalJet(S c) : v(T(static_cast<double>(c))) {}  // NOLINT(google-explicit-constructor)
  explicit IntervalJet(const I& x) : v(x) {}

  bool on(unsigned part) const { return (m & part) != 0; }
  bool valid() const {
    return v.valid() && (!on(kA) || a.valid()) && (Diag || !on(kB) || b.valid()) &&
           (!on(kAB) || ab.valid());
  }
  /// The second derivative part d^2/dz_j dz_k ([0, 0] when structurally zero).
  I second() const { return on(kAB) ? ab : I(T(0.0)); }

  IntervalJet& operator+=(const IntervalJet& y) { return *this = *this + y; }
  IntervalJet& operator-=(const IntervalJet& y) { return *this = *this - y; }
  IntervalJet& operator*=(const IntervalJet& y) { return *this = *this * y; }
  IntervalJet& operator/=(const IntervalJet& y) { return *this = *this / y; }

  friend IntervalJet operator+(const IntervalJet& x, const IntervalJet& y) {
    IntervalJet r(x.v + y.v);
    r.m = x.m | y.m;
    if (r.on(kA)) r.a = x.a + y.a;
    if (!Diag && r.on(kB)) r.b = x.b + y.b;
    if (r.on(kAB)) r.ab = x.ab + y.ab;
    return r;
  }
  friend IntervalJet operator-(const IntervalJet& x) {
    IntervalJet r(-x.v);
    r.m = x.m;
    if (r.on(kA)) r.a = -x.a;
    if (!Diag && r.on(kB)) r.b = -x.b;
    if (r.on(kAB)) r.ab = -x.ab;
    return r;
  }
  friend IntervalJet operator-(const IntervalJet& x, const IntervalJet& y) {
    IntervalJet r(x.v - y.v);
    r.m = x.m | y.m;
    if (r.on(kA)) r.a = x.a - y.a;
    if (!Diag && r.on(kB)) r.b = x.b - y.b;
    if (r.on(kAB)) r.ab = x.ab - y.ab;
    return r;
  }
  // (xy)_a = x_a y + x y_a, (xy)_ab = x_ab y + x_a y_b + x_b y_a + x y_ab.
  friend IntervalJet operator*(const IntervalJet& x, const IntervalJet& y) {
    if (x.m == 0) return scale(y, x.v);
    if (y.m == 0) return scale(x, y.v);
    IntervalJet r(x.v * y.v);
    r.m = (x.m | y.m) & (kA | kB);
    r.a = prod(x, y, kA, x.a, y.a);
    if constexpr (!Diag) r.b = prod(x, y, kB, x.b, y.b);
    I acc(T(0.0));
    bool any = false;
    if (x.on(kAB)) acc = x.ab * y.v, any = true;
    if (y.on(kAB)) acc = acc + x.v * y.ab, any = true;
    if constexpr (Diag) {
      if (x.on(kA) && y.on(kA)) acc = acc + I(T(2.0)) * (x.a * y.a), any = true;
    } else {
      if (x.on(kA) && y.on(kB)) acc = acc + x.a * y.b, any = true;
      if (x.on(kB) && y.on(kA)) acc = acc + x.b * y.a, any = true;
    }
    if (any) {
      r.ab = acc;
      r.m |= kAB;
    }
    return r;
  }
  friend IntervalJet operator/(const IntervalJet& x, const IntervalJet& y) {
    if (y.m == 0) return scale(x, I(T(1.0)) / y.v);  // whole() if y.v holds 0
    return x * recip(y);
  }

  /// x times the interval s (a jet with no derivative parts).
  static IntervalJet scale(const IntervalJet& x, const I& s) {
    IntervalJet r(x.v * s);
    r.m = x.m;
    if (r.on(kA)) r.a = x.a * s;
    if (!Diag && r.on(kB)) r.b = x.b * s;
    if (r.on(kAB)) r.ab = x.ab * s;
    return r;
  }
  /// g(x) for a smooth g with g(x.v) in F0, g' in F1 and g'' in F2 over x.v:
  /// (g(x))_a = g' x_a, (g(x))_ab = g'' x_a x_b + g' x_ab.
  static IntervalJet chain(const IntervalJet& x, const I& F0, const I& F1, const I& F2) {
    IntervalJet r(F0);
    r.m = x.m;
    if (x.on(kA)) r.a = F1 * x.a;
    if (!Diag && x.on(kB)) r.b = F1 * x.b;
    I acc(T(0.0));
    bool any = false;
    if (x.on(kAB)) acc = F1 * x.ab, any = true;
    if constexpr (Diag) {
      if (x.on(kA)) acc = acc + F2 * square(x.a), any = true;
    } else {
      if (x.on(kA) && x.on(kB)) acc = acc + F2 * (x.a * x.b), any = true;
    }
    if (any) {
      r.ab = acc;
      r.m |= kAB;
    }
    return r;
  }
  static IntervalJet recip(const IntervalJet& y) {
    const I R = I(T(1.0)) / y.v;  // whole() if y.v holds 0
    if (y.m == 0) return IntervalJet(R);
    const I R2 = square(R);
    return chain(y, R, -R2, I(T(2.0)) * (R * R2));  // 1/y: -1/y^2, 2/y^3 (R, R2: one sign each)
  }

 private:
  // x_p y + x y_p over the parts that are on.
  static I prod(const IntervalJet& x, const IntervalJet& y, unsigned p, const I& xp, const I& yp) {
    if (x.on(p) && y.on(p)) return xp * y.v + x.v * yp;
    if (x.on(p)) return xp * y.v;
    if (y.on(p)) return x.v * yp;
    return I(T(0.0));
  }
};

#define TUBEMPC_JET_MIXED(op)                                                            \
  template <class T, bool D, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  IntervalJet<T, D> operator op(const IntervalJet<T, D>& x, const S& c) {                \
    return x op IntervalJet<T, D>(c);                                                    \
  }                                                                                      \
  template <class T, bool D, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  IntervalJet<T, D> operator op(const S& c, const IntervalJet<T, D>& x) {                \
    return IntervalJet<T, D>(c) op x;                                                    \
  }
TUBEMPC_JET_MIXED(+)
TUBEMPC_JET_MIXED(-)
TUBEMPC_JET_MIXED(*)
TUBEMPC_JET_MIXED(/)
#undef TUBEMPC_JET_MIXED

template <class T, bool D>
IntervalJet<T, D> operator+(const IntervalJet<T, D>& x) {
  return x;
}

// Elementary functions: value, first and second derivative enclosures over x.v (computed only
// when x has derivative parts), with the tightest cheap forms: monotone second derivatives
// from their end points, squares instead of products of equal factors.
template <class T, bool D>
IntervalJet<T, D> sin(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  const auto S = sin(x.v);
  if (x.m == 0) return J(S);
  return J::chain(x, S, cos(x.v), -S);
}
template <class T, bool D>
IntervalJet<T, D> cos(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  const auto C = cos(x.v);
  if (x.m == 0) return J(C);
  return J::chain(x, C, -sin(x.v), -C);
}
template <class T, bool D>
IntervalJet<T, D> tan(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  using I = typename J::I;
  const I t = tan(x.v);
  if (x.m == 0 || !t.valid()) return J(t);
  // tan'' = g(t) = 2 t (1 + t^2) is increasing in t: its end values. In round-to-nearest,
  // g(e) has three roundings of terms of one sign (relative error <= 3.0001 u, u = 2^-53, which
  // is at most 3.0001 ulps): four ulps outward enclose it.
  auto g = [](const T& e) { return 2.0 * e * (1.0 + e * e); };
  using interval_detail::nudge;
  return J::chain(x, t, I(T(1.0)) + square(t), I(nudge(g(t.lo), 4, -1), nudge(g(t.hi), 4, 1)));
}
template <class T, bool D>
IntervalJet<T, D> exp(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  const auto E = exp(x.v);
  if (x.m == 0) return J(E);
  return J::chain(x, E, E, E);
}
template <class T, bool D>
IntervalJet<T, D> log(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  using I = typename J::I;
  const I L = log(x.v);
  if (x.m == 0) return J(L);
  const I R = I(T(1.0)) / x.v;
  return J::chain(x, L, R, -square(R));
}
template <class T, bool D>
IntervalJet<T, D> sqrt(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  using I = typename J::I;
  const I S = sqrt(x.v);
  if (x.m == 0) return J(S);
  const I F1 = I(T(0.5)) / S;  // whole() at 0: sqrt is not C2 there
  return J::chain(x, S, F1, -(F1 / (I(T(2.0)) * x.v)));
}
template <class T, bool D>
IntervalJet<T, D> atan(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  using I = typename J::I;
  const I A = atan(x.v);
  if (x.m == 0) return J(A);
  const I F1 = I(T(1.0)) / (I(T(1.0)) + square(x.v));
  return J::chain(x, A, F1, -(I(T(2.0)) * x.v) * square(F1));
}
template <class T, bool D>
IntervalJet<T, D> tanh(const IntervalJet<T, D>& x) {
  using J = IntervalJet<T, D>;
  using I = typename J::I;
  const I H = tanh(x.v);
  if (x.m == 0) return J(H);
  const I F1 = I(T(1.0)) - square(H);
  return J::chain(x, H, F1, -(I(T(2.0)) * H) * F1);
}
template <class T, bool D>
IntervalJet<T, D> pow(const IntervalJet<T, D>& x, double p) {
  using J = IntervalJet<T, D>;
  using I = typename J::I;
  const I P = pow(x.v, p);
  if (x.m == 0 || p == 0.0) return J(P);
  if (p == 1.0) return x;
  const I ip{T(p)};
  const I F2 = p == 2.0 ? I(T(2.0)) : ip * (ip - I(T(1.0))) * pow(x.v, p - 2.0);
  return J::chain(x, P, ip * pow(x.v, p - 1.0), F2);
}

/// N for Dual<double, N>, else 0 (the automatic bounder's per-group dual directions).
template <class T>
inline constexpr int kDualWidth = 0;
template <int N>
inline constexpr int kDualWidth<Dual<double, N>> = N;

/// A dependency-tracing scalar like the tube Jacobian's (tube/tube_jacobian.hpp): a plain
/// value v and bit masks d (first-order dependence) and n (second-order).
template <class T>
concept DependencyTracer = requires(const T& t) {
  { t.v } -> std::convertible_to<double>;
  t.d.any();
  t.n.any();
};

}  // namespace auto_bounder_detail
}  // namespace tubempc

namespace Eigen {
template <class T, bool D>
struct NumTraits<tubempc::auto_bounder_detail::IntervalJet<T, D>> : NumTraits<double> {
  using Real = tubempc::auto_bounder_detail::IntervalJet<T, D>;
  using NonInteger = tubempc::auto_bounder_detail::IntervalJet<T, D>;
  using Nested = tubempc::auto_bounder_detail::IntervalJet<T, D>;
  using Literal = tubempc::auto_bounder_detail::IntervalJet<T, D>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 8,
    AddCost = 16,
    MulCost = 32
  };
};
}  // namespace Eigen

namespace tubempc {

struct AutoBounderOptions {
  /// K, the pieces of [0, 1] (nested boxes, see above): 1..AutoBounder::kMaxPieces. The
  /// evaluations of f per omega() are K times the groups of nonlinear pairs.
  int pieces = 4;
  /// {j, limit}: the tube OCP keeps |q_j| + sqrt(Q_jj) <= limit (ocp/tube_ocp.hpp).
  std::vector<std::pair<int, double>> domainLimits;
};

template <InputAffineModel M>
class AutoBounder {
 public:
  /// ne: the input directions of a StateInputGain model (above), else 0.
  static constexpr int nx = M::nx, nw = M::nw, nu = M::nu;
  static constexpr int ne = StateInputGain<M> ? nu : 0, nz = nx + nw + ne;
  static constexpr int kMaxPieces = 16;
  static constexpr int kMaxPairs = nz * (nz + 1) / 2;
  static constexpr double kTinyVariance = 1e-30;  ///< keeps d sqrt(Q_jj) finite at 0
  /// Omega depends on q_j, Q_jj of the nonlinear state directions j wherever it is valid (as
  /// omega<tracer> reports): the tube Jacobian traces it once (tube/tube_jacobian.hpp).
  static constexpr bool kFixedDependence = true;
  /// omega<Dual<double, C>>'s value part is omega<double>'s bit for bit (see the file comment,
  /// "The scalar type"): the tube Jacobian takes Omega from its dual pass.
  static constexpr bool kDualValues = true;

  /// A nonlinear pair (j <= k, indices of z = (x, w, u)) and the rows i with d^2 f_i/dz_j dz_k !=
  /// 0.
  struct Pair {
    int j = 0, k = 0;
    std::bitset<nx> rows;
    int group = 0;  ///< the evaluation group it is enclosed in
  };
  /// Pairs enclosed by one evaluation of f per piece: seeds u (and v), the sum of the seeded
  /// inputs. The jet's second part is then u^T H_i v (diag: u^T H_i u), which on each member's
  /// rows reduces to that member's entry, because no other structurally nonzero pair of those
  /// rows is seeded (checked at construction: the Hessian's structure, not sampled values).
  struct Group {
    bool diag = true;
    std::bitset<nz> u, v;
    std::bitset<nx> rows;  ///< the members' rows (disjoint)
    /// The directions the members' entries can depend on: l with d^2 f_i / dz_l dz_j and
    /// d^2 f_i / dz_l dz_k not identically zero for a member (j, k) and row i (the entry depends
    /// on z_l only if d_l of it, a third derivative, can be nonzero: the tracer's pairs (l, j),
    /// (l, k) of that row then are).
    std::bitset<nz> dep;
  };

  /// Throws InvalidInput for pieces outside 1..kMaxPieces or a malformed domain limit.
  explicit AutoBounder(const M& model, const AutoBounderOptions& opt = {})
      : model_(model), pieces_(opt.pieces), domain_(opt.domainLimits) {
    if (pieces_ < 1 || pieces_ > kMaxPieces)
      throw InvalidInput("auto bounder: pieces must be in 1.." + std::to_string(kMaxPieces));
    for (const auto& [j, lim] : domain_)
      if (j < 0 || j >= nx || !(std::isfinite(lim) && lim > 0))
        throw InvalidInput("auto bounder: a domain limit needs a state index in 0.." +
                           std::to_string(nx - 1) + " and a positive finite limit");
    findStructure();
    const auto& W = model_.system().W;
    for (int m = 0; m < nw; ++m) {
      qw_[m] = W.q(m);
      rw_[m] = interval_detail::nextUp(std::sqrt(std::max(W.Q(m, m), 0.0)));
    }
    // Break points t_p = p / K (doubles) and enclosures of w_p = (t_p - t_p-1)(1 - (t_p +
    // t_p-1) / 2) = int_{t_p-1}^{t_p} (1 - t) dt.
    double tprev = 0.0;
    for (int p = 0; p < pieces_; ++p) {
      const double t = p + 1 == pieces_ ? 1.0 : static_cast<double>(p + 1) / pieces_;
      const Interval w =
          (Interval(t) - Interval(tprev)) * (Interval(1.0) - (Interval(t) + Interval(tprev)) * 0.5);
      t_[p] = t;
      wlo_[p] = w.lo;
      whi_[p] = w.hi;
      tprev = t;
    }
    // The final sums (per row: 3 operations and one addition per pair; then sum_k om_k and
    // two products) have relative error <= (count) u, u = 2^-53; 4x that covers it.
    slack_ = 1.0 + 4.0 * (4.0 * npairs_ + nx + 8.0) * 0x1p-53;
  }

  const char* name() const { return "auto"; }
  const M& model() const { return model_; }
  int pieces() const { return pieces_; }
  const std::vector<std::pair<int, double>>& domainLimits() const { return domain_; }

  /// The nonlinear directions N (indices of z = (x, w, u), states first) and the pairs.
  int directionCount() const { return ndirs_; }
  int direction(int t) const { return dirs_[t]; }
  int pairCount() const { return npairs_; }
  const Pair& pair(int a) const { return pairs_[a]; }
  int groupCount() const { return ngroups_; }
  const Group& group(int g) const { return groups_[g]; }
  /// Evaluations of f per omega(): pieces x groups.
  int evaluations() const { return pieces_ * ngroups_; }

  /// Omega(q, Q) of a model with a constant G.
  template <class T>
  bool omega(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, Mat<nx, nx, T>& Omega) const
      requires(ne == 0) {
    return omegaAt<T>(q, Q, nullptr, nullptr, Omega);
  }

  /// Omega(q, Q, u_x, K) of a StateInputGain model (above): the inputs range over the box of
  /// centre u_x and radii sqrt((K Q K^T)_ll), rounded up.
  template <class T>
  bool omega(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const Vec<nu, T>& ux,
             const Mat<nu, nx, T>& K, Mat<nx, nx, T>& Omega) const requires(ne > 0) {
    using interval_detail::nudge;
    using interval_detail::value;
    using std::abs;
    using std::sqrt;
    std::array<T, nu> uc, ur;
    for (int l = 0; l < nu; ++l) {
      // s = K_l Q K_l^T and a bound on its rounding error (2 nx^2 operations of magnitude at
      // most sum |K_li Q_ij K_lj|).
      T s(0.0);
      double mag = 0.0;
      for (int i = 0; i < nx; ++i)
        for (int j = 0; j < nx; ++j) {
          s += K(l, i) * Q(i, j) * K(l, j);
          mag += std::abs(value(K(l, i)) * value(Q(i, j)) * value(K(l, j)));
        }
      uc[l] = ux(l);
      const T r = sqrt(s + (4.0 * nx * nx * 0x1p-53 * mag + kTinyVariance));
      if constexpr (auto_bounder_detail::DependencyTracer<T>)
        ur[l] = r;  // the tracer needs the dependence only
      else
        ur[l] = nudge(r, 1, 1);
    }
    return omegaAt<T>(q, Q, uc.data(), ur.data(), Omega);
  }

  /// Omega of a StateInputGain model with the inputs over the box u_c +- u_r (e.g. every
  /// input (7) allows: the invariant set's LMI, whose gain is not known yet).
  bool omegaBox(const Vec<nx>& q, const Mat<nx, nx>& Q, const Vec<nu>& uc, const Vec<nu>& ur,
                Mat<nx, nx>& Omega) const requires(ne > 0) {
    return omegaAt<double>(q, Q, uc.data(), ur.data(), Omega);
  }

 private:
  // omega() with the input directions' centres and radii uc, ur (ne entries; null if ne = 0).
  template <class T>
  bool omegaAt(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const T* uc, const T* ur,
               Mat<nx, nx, T>& Omega) const {
    using interval_detail::value;
    Omega.setZero();
    if (npairs_ == 0) return true;
    if constexpr (auto_bounder_detail::DependencyTracer<T>) {
      // The tube Jacobian's tracer needs the values and which inputs Omega depends on: the
      // values from omega<double> (bitwise what every T computes), the dependence on q_j and
      // Q_jj for the states j in N (every diagonal entry depends on all of them through
      // sum_k om_k). Much cheaper than tracing every interval operation.
      Vec<nx> qv;
      Mat<nx, nx> Qv, Ov;
      for (int i = 0; i < nx; ++i) {
        qv(i) = value(q(i));
        for (int j = 0; j < nx; ++j) Qv(i, j) = value(Q(i, j));
      }
      std::array<double, ne + 1> ucv{}, urv{};
      for (int l = 0; l < ne; ++l) ucv[l] = value(uc[l]), urv[l] = value(ur[l]);
      if (!omegaAt<double>(qv, Qv, ucv.data(), urv.data(), Ov)) return false;
      T dep(0.0);
      for (int t = 0; t < ndirs_; ++t) {
        const int m = dirs_[t];
        if (m < nx) dep += q(m) * q(m) + Q(m, m) * Q(m, m);
        if (m >= nx + nw)
          dep += uc[m - nx - nw] * uc[m - nx - nw] + ur[m - nx - nw] * ur[m - nx - nw];
      }
      for (int i = 0; i < nx; ++i)
        if (rowNonlinear_.test(i)) Omega(i, i) = T(Ov(i, i)) + dep * 0.0;  // value exact
      return true;
    } else {
      return enclosed<T>(q, Q, uc, ur, Omega);
    }
  }

  template <class T>
  bool enclosed(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const T* uc, const T* ur,
                Mat<nx, nx, T>& Omega) const {
    using I = BasicInterval<T>;
    using interval_detail::nudge;
    using interval_detail::value;
    using std::sqrt;
    // Centres and radii of the nonlinear directions.
    std::array<T, nz> c, r;
    for (int t = 0; t < ndirs_; ++t) {
      const int m = dirs_[t];
      if (m < nx) {
        c[m] = q(m);
        r[m] = nudge(T(sqrt(Q(m, m) + kTinyVariance)), 1, 1);
      } else if (m < nx + nw) {
        c[m] = T(qw_[m - nx]);
        r[m] = T(rw_[m - nx]);
      } else {
        c[m] = uc[m - nx - nw];
        r[m] = ur[m - nx - nw];
      }
      if (!std::isfinite(value(c[m])) || !std::isfinite(value(r[m]))) return false;
    }
    for (int m = 0; m < nx; ++m)
      if (!std::isfinite(value(q(m)))) return false;

    std::array<T, nx> U, L;
    U.fill(T(0.0));
    L.fill(T(0.0));
    std::array<I, nx> Hc;
    for (int g = 0, a = 0; g < ngroups_; ++g) {
      const Group& gr = groups_[g];
      if (!encloseGroup<T>(q, c, r, gr, Hc)) return false;
      for (; a < npairs_ && pairs_[order_[a]].group == g; ++a)
        combine<T>(pairs_[order_[a]], Hc, r, U, L);
    }
    // |n_i| <= om_i; Omega = diag(om_i sum_k om_k), the smallest-trace ellipsoid around the box.
    std::array<T, nx> om;
    T sum(0.0);
    for (int i = 0; i < nx; ++i) {
      om[i] = value(U[i]) >= value(-L[i]) ? U[i] : T(-L[i]);
      sum += om[i];
    }
    if (!std::isfinite(value(sum))) return false;
    for (int i = 0; i < nx; ++i)
      if (rowNonlinear_.test(i)) Omega(i, i) = om[i] * sum * slack_;
    return true;
  }

  // The bounds on n_i of one pair's term d_j d_k Hc_ijk (counted twice for j != k).
  template <class T>
  static void combine(const Pair& pr, const std::array<BasicInterval<T>, nx>& Hc,
                      const std::array<T, nz>& r, std::array<T, nx>& U, std::array<T, nx>& L) {
    using interval_detail::value;
    for (int i = 0; i < nx; ++i) {
      if (!pr.rows.test(i)) continue;
      const BasicInterval<T>& h = Hc[i];
      if (pr.j == pr.k) {
        const T r2 = r[pr.j] * r[pr.j];
        if (value(h.hi) > 0.0) U[i] += h.hi * r2;
        if (value(h.lo) < 0.0) L[i] += h.lo * r2;
      } else {
        const T mag = value(-h.lo) > value(h.hi) ? T(-h.lo) : h.hi;
        const T term = mag * (2.0 * r[pr.j] * r[pr.k]);
        U[i] += term;
        L[i] -= term;
      }
    }
  }

  // enclose() for group gr. For T = Dual<double, C> the group's entries depend on the centres
  // and radii of its own directions only (Group::dep): the jets then carry just the dual
  // directions seeded on those (2 or 4 of C, e.g. q_l and Q_ll of the quadruple tank's one
  // tank), and the result's other directions are zero. Each dual direction is computed on its
  // own, so the kept ones are bitwise the full pass's; the dropped ones are exactly zero there
  // (up to the sign of a zero, which no caller sees: a zero derivative adds nothing).
  template <class T, class QV>
  bool encloseGroup(const QV& q, const std::array<T, nz>& c, const std::array<T, nz>& r,
                    const Group& gr, std::array<BasicInterval<T>, nx>& Hc) const {
    if constexpr (auto_bounder_detail::kDualWidth < T >> 2) {
      constexpr int C = auto_bounder_detail::kDualWidth<T>;
      std::array<int, C> keep;
      int nk = 0;
      for (int t = 0; t < C; ++t) {
        bool seeded = false;
        for (int s = 0; s < ndirs_ && !seeded; ++s)
          if (const int m = dirs_[s]; gr.dep.test(m)) seeded = c[m].d[t] != 0.0 || r[m].d[t] != 0.0;
        if (seeded) keep[nk++] = t;
      }
      if (nk <= 2) return encloseReduced<T, 2>(q, c, r, gr, keep.data(), nk, Hc);
      if constexpr (C > 4)
        if (nk <= 4) return encloseReduced<T, 4>(q, c, r, gr, keep.data(), nk, Hc);
    }
    return gr.diag ? enclose<T, true>(q, c, r, gr, Hc) : enclose<T, false>(q, c, r, gr, Hc);
  }
  // encloseGroup() with the K-direction duals of the nk kept directions keep[0..nk).
  template <class T, int K, class QV>
  bool encloseReduced(const QV& q, const std::array<T, nz>& c, const std::array<T, nz>& r,
                      const Group& gr, const int* keep, int nk,
                      std::array<BasicInterval<T>, nx>& Hc) const {
    using D = Dual<double, K>;
    std::array<D, nz> cr, rr;
    for (int s = 0; s < ndirs_; ++s) {
      const int m = dirs_[s];
      cr[m] = D(c[m].v);
      rr[m] = D(r[m].v);
      if (gr.dep.test(m))
        for (int k = 0; k < nk; ++k) {
          cr[m].d[k] = c[m].d[keep[k]];
          rr[m].d[k] = r[m].d[keep[k]];
        }
    }
    std::array<BasicInterval<D>, nx> Hr;
    const bool ok =
        gr.diag ? enclose<D, true>(q, cr, rr, gr, Hr) : enclose<D, false>(q, cr, rr, gr, Hr);
    if (!ok) return false;
    auto widen = [&](const D& x) {
      T y(x.v);
      for (int k = 0; k < nk; ++k) y.d[keep[k]] = x.d[k];
      return y;
    };
    for (int i = 0; i < nx; ++i)
      if (gr.rows.test(i)) Hc[i] = BasicInterval<T>(widen(Hr[i].lo), widen(Hr[i].hi));
    return true;
  }

  // Hc_i = sum_p w_p [u^T H_i v over B(t_p)] for the rows of group gr: one jet evaluation of f
  // per piece. False where an enclosure is not finite. q: only the values are read.
  template <class T, bool Diag, class QV>
  bool enclose(const QV& q, const std::array<T, nz>& c, const std::array<T, nz>& r, const Group& gr,
               std::array<BasicInterval<T>, nx>& Hc) const {
    using I = BasicInterval<T>;
    using J = auto_bounder_detail::IntervalJet<T, Diag>;
    using interval_detail::nudge;
    using interval_detail::value;
    // The inputs outside N: constants at the centre (the Hessian does not depend on them; an
    // input direction outside N enters linearly with a constant gain: any value will do).
    Vec<nx, J> x, out;
    Vec<nw, J> w;
    Vec<nu, J> u;
    for (int m = 0; m < nx; ++m)
      if (!isDir_[m]) x(m) = J(I(T(value(q(m)))));
    for (int m = 0; m < nw; ++m)
      if (!isDir_[nx + m]) w(m) = J(I(T(qw_[m])));
    for (int m = 0; m < ne; ++m)
      if (!isDir_[nx + nw + m]) u(m) = J(I(T(0.0)));
    for (int i = 0; i < nx; ++i) Hc[i] = I(T(0.0));
    for (int p = 0; p < pieces_; ++p) {
      for (int t = 0; t < ndirs_; ++t) {
        const int m = dirs_[t];
        const T rr = nudge(T(t_[p] * r[m]), 1, 1);
        J& in = m < nx ? x(m) : m < nx + nw ? w(m - nx) : u(m - nx - nw);
        in = J(I(nudge(T(c[m] - rr), 1, -1), nudge(T(c[m] + rr), 1, 1)));
        if (gr.u.test(m)) {
          in.a = I(T(1.0));
          in.m |= J::kA;
        }
        if (!Diag && gr.v.test(m)) {
          in.b = I(T(1.0));
          in.m |= J::kB;
        }
      }
      field<J>(x, w, u, out);
      for (int i = 0; i < nx; ++i)
        if (!out(i).valid()) return false;
      const I wp{T(wlo_[p]), T(whi_[p])};
      for (int i = 0; i < nx; ++i)
        if (gr.rows.test(i)) Hc[i] += wp * out(i).second();
    }
    for (int i = 0; i < nx; ++i)
      if (gr.rows.test(i) && !Hc[i].valid()) return false;
    return true;
  }

  // f(x, w), plus G(x) u for a StateInputGain model: fe of the file comment.
  template <class S>
  void field(const Vec<nx, S>& x, const Vec<nw, S>& w, const Vec<nu, S>& u, Vec<nx, S>& out) const {
    if constexpr (ne > 0) {
      fieldRhs<M, S>(model_, x, u, w, out);
    } else {
      (void)u;
      model_.template f<S>(x, w, out);
    }
  }

  void findStructure() {
    using P = auto_bounder_detail::PairTrace<nz>;
    Vec<nx, P> x, out;
    Vec<nw, P> w;
    Vec<nu, P> u;
    for (int m = 0; m < nx; ++m) x(m) = P::variable(0.0, m);
    for (int m = 0; m < nw; ++m) w(m) = P::variable(model_.system().W.q(m), nx + m);
    for (int m = 0; m < nu; ++m) u(m) = ne > 0 ? P::variable(0.0, nx + nw + m) : P(0.0);
    field<P>(x, w, u, out);
    std::bitset<nz> used;
    npairs_ = 0;
    for (int j = 0; j < nz; ++j)
      for (int k = j; k < nz; ++k) {
        Pair pr;
        pr.j = j;
        pr.k = k;
        for (int i = 0; i < nx; ++i)
          if (out(i).pair(j, k)) pr.rows.set(i);
        if (pr.rows.none()) continue;
        pairs_[npairs_++] = pr;
        rowNonlinear_ |= pr.rows;
        used.set(j);
        used.set(k);
      }
    ndirs_ = 0;
    for (int m = 0; m < nz; ++m) {
      isDir_[m] = used.test(m);
      if (isDir_[m]) dirs_[ndirs_++] = m;
    }
    // Greedy grouping: a pair joins the first group of its kind (diagonal or not) in which, for
    // every member's rows, the seeding still reaches exactly one structurally nonzero pair.
    auto reached = [&](int i, const Group& g) {
      int n = 0;
      for (int a = 0; a < nz; ++a)
        for (int b = a; b < nz; ++b)
          if (out(i).pair(a, b) &&
              (g.diag ? g.u.test(a) && g.u.test(b)
                      : (g.u.test(a) && g.v.test(b)) || (g.v.test(a) && g.u.test(b))))
            ++n;
      return n;
    };
    auto fits = [&](const Group& g) {
      if (!g.diag && (g.u & g.v).any()) return false;
      for (int i = 0; i < nx; ++i)
        if (g.rows.test(i) && reached(i, g) != 1) return false;
      return true;
    };
    ngroups_ = 0;
    for (int a = 0; a < npairs_; ++a) {
      Pair& pr = pairs_[a];
      const bool diag = pr.j == pr.k;
      bool placed = false;
      for (int g = 0; g < ngroups_ && !placed; ++g) {
        if (groups_[g].diag != diag) continue;
        for (int flip = 0; flip < (diag ? 1 : 2) && !placed; ++flip) {
          Group cand = groups_[g];
          cand.u.set(flip ? pr.k : pr.j);
          if (!diag) cand.v.set(flip ? pr.j : pr.k);
          if ((cand.rows & pr.rows).any()) continue;
          cand.rows |= pr.rows;
          if (fits(cand)) {
            groups_[g] = cand;
            pr.group = g;
            placed = true;
          }
        }
      }
      if (!placed) {
        Group g;
        g.diag = diag;
        g.u.set(pr.j);
        if (!diag) g.v.set(pr.k);
        g.rows = pr.rows;
        pr.group = ngroups_;
        groups_[ngroups_++] = g;
      }
    }
    int n = 0;
    for (int g = 0; g < ngroups_; ++g)
      for (int a = 0; a < npairs_; ++a)
        if (pairs_[a].group == g) order_[n++] = a;
    for (int a = 0; a < npairs_; ++a) {
      const Pair& pr = pairs_[a];
      for (int i = 0; i < nx; ++i)
        if (pr.rows.test(i))
          for (int l = 0; l < nz; ++l)
            if (out(i).pair(l, pr.j) && out(i).pair(l, pr.k)) groups_[pr.group].dep.set(l);
    }
  }

  M model_;
  int pieces_;
  std::vector<std::pair<int, double>> domain_;
  std::array<Pair, kMaxPairs> pairs_{};
  int npairs_ = 0;
  std::array<Group, kMaxPairs> groups_{};
  int ngroups_ = 0;
  std::array<int, kMaxPairs> order_{};  ///< pair indices, group by group
  std::array<int, nz> dirs_{};
  std::array<bool, nz> isDir_{};
  int ndirs_ = 0;
  std::bitset<nx> rowNonlinear_;
  std::array<double, nw> qw_{}, rw_{};
  std::array<double, kMaxPieces> t_{}, wlo_{}, whi_{};
  double slack_ = 1.0;
};

}  // namespace tubempc
