// The initial set of a tube handed over after a computation delay (docs/handover.md).
// A tube planned from the measurement x_hat = x(t_k) starts at the hand-over instant
// t_h = t_k + d with an ellipsoid E(q0, Q0) that holds x(t_h) for every admissible
// disturbance and every input the low level can apply meanwhile, by construction:
//   - enclose: over steps of at most 10 ms, an a-priori box B holding x on the step,
//     verified by one Picard step (X + [0, h] F(B) inside B, F an interval enclosure of
//     f(x, w) + G u over B x box(W) x the input box, X the box at the step's start), then
//     refined; the box X + h F(B) starts the next step; Q0 is the smallest-trace diagonal
//     ellipsoid around the last box, which holds x(t_h);
//   - inherit: while x(t_k) is in the active tube, Theorem 1 keeps x(t_h) in its
//     cross-section E(q_a(t_h), Q_a(t_h));
//   - fuse (the default): both hold, so x(t_h) is in their intersection; Q0 is the
//     smallest-trace member of the standard family of ellipsoids that contain the
//     intersection of two ellipsoids. It is never larger (in trace) than either.
// Everything is fixed size: no allocation, no exceptions (it runs in the high level).
#pragma once
#include <Eigen/Cholesky>
#include <cmath>
#include <cstdint>

#include "tubempc/core/interval.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

enum class HandoverMethod : std::uint8_t { Enclose, Inherit, Fuse };

inline const char* to_string(HandoverMethod m) {
  switch (m) {
    case HandoverMethod::Enclose:
      return "enclose";
    case HandoverMethod::Inherit:
      return "inherit";
    case HandoverMethod::Fuse:
      return "fuse";
  }
  return "?";
}

/// An axis-aligned box lo <= x <= hi.
template <int N>
struct Box {
  Vec<N> lo, hi;
  Vec<N> mid() const { return 0.5 * (lo + hi); }
  Vec<N> rad() const { return 0.5 * (hi - lo); }
  bool contains(const Box& b) const {
    return (b.lo.array() >= lo.array()).all() && (b.hi.array() <= hi.array()).all();
  }
};

/// The box of the vector field f(x, w) + G(x) u over x in X, w in box(W), u in [ulo, uhi] (an
/// interval evaluation of the model's generic f). False where it is not finite.
template <InputAffineModel M>
bool rateBox(const M& m, const Box<M::nx>& X, const Box<M::nu>& U, Box<M::nx>& V) {
  constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  const auto& sys = m.system();
  Vec<nx, Interval> xi, fi;
  Vec<nw, Interval> wi;
  for (int i = 0; i < nx; ++i) xi(i) = Interval(X.lo(i), X.hi(i));
  for (int i = 0; i < nw; ++i) {
    const double r = std::sqrt(std::max(sys.W.Q(i, i), 0.0));
    wi(i) = Interval::out(sys.W.q(i) - r, sys.W.q(i) + r, 1);
  }
  m.template f<Interval>(xi, wi, fi);
  Mat<nx, nu, Interval> G;  // G(X) in interval arithmetic for a G(x) (method section 11)
  if constexpr (StateInputGain<M>) m.template inputGain<Interval>(xi, G);
  for (int i = 0; i < nx; ++i) {
    Interval acc = fi(i);
    for (int j = 0; j < nu; ++j) {
      if constexpr (StateInputGain<M>)
        acc += G(i, j) * Interval(U.lo(j), U.hi(j));
      else if (sys.G(i, j) != 0.0)
        acc += Interval(sys.G(i, j)) * Interval(U.lo(j), U.hi(j));
    }
    if (!acc.valid()) return false;
    V.lo(i) = acc.lo;
    V.hi(i) = acc.hi;
  }
  return true;
}

/// A box B holding x(t) for t in [0, h] from any x(0) in X, verified by one Picard step
/// (X + [0, h] F(B) inside B) and then refined (each refinement is valid for the same
/// reason). False when no candidate verifies (rates without a finite enclosure, or h too
/// long for the model's time scale).
template <InputAffineModel M>
bool aprioriBox(const M& m, const Box<M::nx>& X, double h, const Box<M::nu>& U, Box<M::nx>& B) {
  constexpr int nx = M::nx;
  Box<nx> V, C;
  if (!rateBox(m, X, U, V)) return false;
  // A guess twice the motion the rates on X give (plus a floor), widened until verified.
  Vec<nx> grow = 2.0 * h * V.lo.cwiseAbs().cwiseMax(V.hi.cwiseAbs()) +
                 Vec<nx>::Constant(1e-9).cwiseMax(1e-9 * X.hi.cwiseAbs());
  bool verified = false;
  for (int it = 0; it < 30 && !verified; ++it) {
    B = {X.lo - grow, X.hi + grow};
    if (!rateBox(m, B, U, V)) return false;
    C = {X.lo + (h * V.lo).cwiseMin(0.0), X.hi + (h * V.hi).cwiseMax(0.0)};
    verified = B.contains(C);
    grow = 2.0 * (C.hi - X.hi).cwiseMax(X.lo - C.lo).cwiseMax(grow);
  }
  if (!verified) return false;
  for (int it = 0; it < 3; ++it) {
    B = C;
    if (!rateBox(m, B, U, V)) return false;
    C.lo = (X.lo + (h * V.lo).cwiseMin(0.0)).cwiseMax(B.lo);
    C.hi = (X.hi + (h * V.hi).cwiseMax(0.0)).cwiseMin(B.hi);
  }
  B = C;
  return true;
}

/// Encloses the motion over [0, d] from x(0) = x0 with inputs in U and disturbances in W:
/// `path` holds x(t) for every t in [0, d], `end` holds x(d). The delay is cut into steps of
/// at most hmax, each with its own verified a-priori box (one Picard step over all of d
/// fails once d times the model's rates' Lipschitz constant nears 1); the end box of a step
/// is X + h F(B), the start set of the next. False when a step does not verify.
template <InputAffineModel M>
bool encloseMotion(const M& m, const Vec<M::nx>& x0, double d, const Box<M::nu>& U,
                   Box<M::nx>& path, Box<M::nx>& end, double hmax = 0.01) {
  constexpr int nx = M::nx;
  if (!(d >= 0) || !x0.allFinite() || !(hmax > 0)) return false;
  const int n = std::max(1, static_cast<int>(std::ceil(d / hmax - 1e-9)));
  const double h = d / n;
  Box<nx> X{x0, x0}, B, V;
  path = X;
  for (int s = 0; s < n; ++s) {
    if (!aprioriBox(m, X, h, U, B) || !rateBox(m, B, U, V)) return false;
    path.lo = path.lo.cwiseMin(B.lo);
    path.hi = path.hi.cwiseMax(B.hi);
    X.lo = (X.lo + h * V.lo).cwiseMax(B.lo);
    X.hi = (X.hi + h * V.hi).cwiseMin(B.hi);
  }
  end = X;
  return true;
}

/// The smallest-trace diagonal ellipsoid around the box centre +- r, plus floor * I so that
/// it is positive definite: Q = diag(r_i sum_j r_j) (sum_i r_i^2 / Q_ii = 1 at the corners).
template <int N>
Mat<N, N> boxEllipsoid(const Vec<N>& r, double floor) {
  const double s = r.sum();
  Mat<N, N> Q = Mat<N, N>::Zero();
  for (int i = 0; i < N; ++i) Q(i, i) = r(i) * s + floor;
  return Q;
}

/// An ellipsoid E(c, Q) holding E(c1, Q1) ∩ E(c2, Q2): the member of the family
/// { x : t |x - c1|^2_{Q1^-1} + (1 - t) |x - c2|^2_{Q2^-1} <= 1 }, t in [0, 1], of smallest
/// trace (golden-section search; t = 0 and 1 are E2 and E1 themselves). False when the
/// intersection is empty or a matrix is not positive definite.
template <int N>
bool fuseEllipsoids(const Vec<N>& ca, const Mat<N, N>& Qa, const Vec<N>& cb, const Mat<N, N>& Qb,
                    Vec<N>& c, Mat<N, N>& Q) {
  // E1 the smaller one: the origin at its centre keeps the forms of the order of E2.
  const bool swap = Qa.trace() > Qb.trace();
  const Vec<N>&c1 = swap ? cb : ca, &c2 = swap ? ca : cb;
  const Mat<N, N>&Q1 = swap ? Qb : Qa, &Q2 = swap ? Qa : Qb;
  const Eigen::LLT<Mat<N, N>> l1(Q1), l2(Q2);
  if (l1.info() != Eigen::Success || l2.info() != Eigen::Success) return false;
  // Work relative to c1 (c1 -> 0, c2 -> e): the quadratic forms then stay of the order of
  // the ellipsoids, not of |c|^2 / eps, which would cancel catastrophically.
  const Mat<N, N> I = Mat<N, N>::Identity();
  const Mat<N, N> W1 = l1.solve(I), W2 = l2.solve(I);
  const Vec<N> e = c2 - c1, b2 = W2 * e;
  const double s2 = e.dot(b2);
  auto member = [&](double t, Vec<N>& cc, Mat<N, N>& QQ) -> double {
    const Mat<N, N> X = t * W1 + (1 - t) * W2;
    const Eigen::LLT<Mat<N, N>> lx(X);
    if (lx.info() != Eigen::Success) return INFINITY;
    const Vec<N> b = (1 - t) * b2;
    const Vec<N> y = lx.solve(b);
    const double scale = 1.0 - ((1 - t) * s2 - b.dot(y));
    if (!(scale > 0)) return -1.0;  // empty intersection
    cc = c1 + y;
    QQ = scale * lx.solve(I);
    return QQ.trace();
  };
  Vec<N> cc;
  Mat<N, N> QQ;
  constexpr double g = 0.6180339887498949;
  double a = 0, b = 1, x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = member(x1, cc, QQ), f2 = member(x2, cc, QQ);
  if (f1 < 0 || f2 < 0) return false;
  for (int it = 0; it < 40; ++it) {
    if (f1 < f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - g * (b - a);
      f1 = member(x1, cc, QQ);
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + g * (b - a);
      f2 = member(x2, cc, QQ);
    }
    if (f1 < 0 || f2 < 0) return false;
  }
  // Compare the interior optimum with the two end points (the original ellipsoids).
  const double fm = member(0.5 * (a + b), cc, QQ);
  if (fm < 0) return false;
  c = cc;
  Q = QQ;
  if (Q1.trace() < Q.trace()) {
    c = c1;
    Q = Q1;
  }
  if (Q2.trace() < Q.trace()) {
    c = c2;
    Q = Q2;
  }
  Q = 0.5 * (Q + Q.transpose());
  return true;
}

}  // namespace tubempc
