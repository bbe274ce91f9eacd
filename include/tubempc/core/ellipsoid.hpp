// Ellipsoids E(q, Q) = { q + Q^(1/2) v : |v|_2 <= 1 } (the notation of docs/method.md) and
// the operations the tube needs: support function, point containment, uniform sampling.
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "tubempc/core/types.hpp"

namespace tubempc {

template <int N>
struct Ellipsoid {
  Vec<N> q = Vec<N>::Zero();        ///< centre
  Mat<N, N> Q = Mat<N, N>::Zero();  ///< shape, symmetric positive semidefinite
};

/// Support function h(c) = max_{x in E(q,Q)} c^T x = c^T q + sqrt(c^T Q c).
template <int N>
double support(const Ellipsoid<N>& e, const Vec<N>& c) {
  return c.dot(e.q) + std::sqrt(std::max(0.0, c.dot(e.Q * c)));
}

/// (x - q)^T Q^-1 (x - q): <= 1 inside, 1 on the boundary. Q must be positive definite;
/// returns +inf when it is not (a degenerate ellipsoid contains no neighbourhood).
template <int N>
double ellipsoidRatio(const Ellipsoid<N>& e, const Vec<N>& x) {
  Eigen::LLT<Mat<N, N>> llt(e.Q);
  if (llt.info() != Eigen::Success) return INFINITY;
  const Vec<N> y = llt.matrixL().solve(x - e.q);
  return y.squaredNorm();
}

/// Point containment with a relative tolerance on the ratio above.
template <int N>
bool contains(const Ellipsoid<N>& e, const Vec<N>& x, double tol = 0.0) {
  return ellipsoidRatio(e, x) <= 1.0 + tol;
}

/// A gauge of E(q1, Q1) inside E(q2, Q2), given the Cholesky factor L2 of Q2: every point
/// q1 + Q1^(1/2) v, |v| <= 1, has |L2^-1 (x - q2)| <= |L2^-1 (q1 - q2)| + |L2^-1 Q1^(1/2)|_2,
/// so a value <= 1 proves containment (sufficient; exact for concentric ellipsoids). The
/// spectral norm, not the trace of method section 3's smooth condition: tighter by up to
/// sqrt(N). Fixed size: allocates nothing. +inf when an input is not finite.
template <int N>
double containmentGauge(const Vec<N>& q1, const Mat<N, N>& Q1, const Vec<N>& q2,
                        const Eigen::LLT<Mat<N, N>>& L2) {
  const Vec<N> d = L2.matrixL().solve(q1 - q2);
  Mat<N, N> S = L2.matrixL().solve(Q1);
  S = L2.matrixL().solve(S.transpose()).eval();  // L2^-1 Q1 L2^-T (Q1 symmetric)
  const Mat<N, N> Ssym = 0.5 * (S + S.transpose());
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Ssym, Eigen::EigenvaluesOnly);
  const double lmax = es.eigenvalues().maxCoeff();
  const double g = d.norm() + std::sqrt(std::max(lmax, 0.0));
  return std::isfinite(g) && es.info() == Eigen::Success ? g : INFINITY;
}

/// A square root L (L L^T = Q) for sampling, by eigen-decomposition so that a
/// semidefinite Q (a disturbance set that is flat in some direction) works too.
template <int N>
Mat<N, N> ellipsoidFactor(const Mat<N, N>& Q) {
  Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Q);
  const Vec<N> s = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * s.asDiagonal();
}

/// A unit vector drawn uniformly on the sphere S^(N-1).
template <int N, class Rng>
Vec<N> sampleUnitSphere(Rng& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vec<N> v;
  do {
    for (int i = 0; i < N; ++i) v(i) = g(rng);
  } while (v.norm() < 1e-12);
  return v / v.norm();
}

/// A point drawn uniformly (by volume) in the unit ball of R^N.
template <int N, class Rng>
Vec<N> sampleUnitBall(Rng& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // The radius first, in its own statement: the operands of one expression are unsequenced,
  // and GCC and Clang draw them in opposite orders (the same seed gave different runs).
  const double radius = std::pow(u(rng), 1.0 / N);
  return sampleUnitSphere<N>(rng) * radius;
}

/// Uniform in E(q, Q), given the factor L = ellipsoidFactor(Q).
template <int N, class Rng>
Vec<N> sampleInside(const Vec<N>& q, const Mat<N, N>& L, Rng& rng) {
  return q + L * sampleUnitBall<N>(rng);
}

/// On the boundary of E(q, Q) (uniform on the sphere before the linear map).
template <int N, class Rng>
Vec<N> sampleBoundary(const Vec<N>& q, const Mat<N, N>& L, Rng& rng) {
  return q + L * sampleUnitSphere<N>(rng);
}

}  // namespace tubempc
