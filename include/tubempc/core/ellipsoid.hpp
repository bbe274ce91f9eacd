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
