// The natural boundary feedback law mu of method section 5:
//   mu(t, x) = u_x                              if c^T M c <= tol
//   mu(t, x) = u_x - M c / sqrt(c^T M c)        otherwise,
//   M = K Q K^T,  c = G^T Q^-1 (x - q)   (G(x)^T Q^-1 (x - q) for a G(x), method section 11).
// mu minimises the rate of (x - q)^T Q^-1 (x - q) over the input ellipsoid E(u_x, M),
// which the tightened bounds (7) keep inside U; so it never leaves the input box and
// does at least as well as the linear law u_x - K (x - q) that Theorem 1 certifies.
// Everything independent of x is prepared once per tube sample (FeedbackSample), so one
// evaluation is about 2 nu nx + 2 nu^2 + nx flops; no allocation, no exceptions.
#pragma once
#include <Eigen/Cholesky>  // LLT for the users of this header
#include <cmath>

#include "tubempc/core/types.hpp"

namespace tubempc {

template <int NX, int NU>
struct FeedbackSample {
  Vec<NX> q = Vec<NX>::Zero();               ///< tube centre q(t)
  Vec<NU> ux = Vec<NU>::Zero();              ///< centre input u_x(t)
  Mat<NU, NU> M = Mat<NU, NU>::Zero();       ///< K Q K^T
  Mat<NU, NX> GtQinv = Mat<NU, NX>::Zero();  ///< G^T Q^-1
  double zeroTol = 0.0;                      ///< absolute threshold on c^T M c
};

enum class MuStatus {
  Boundary,     ///< x - q has a component the input can act on: mu on the boundary of E(u_x, M)
  Centre,       ///< c^T M c below tolerance (a subspace through q): mu = u_x
  InvalidState  ///< x is not finite: mu = u_x, the safest input the tube knows
};

inline const char* to_string(MuStatus s) {
  switch (s) {
    case MuStatus::Boundary:
      return "boundary";
    case MuStatus::Centre:
      return "centre";
    case MuStatus::InvalidState:
      return "invalid state";
  }
  return "?";
}

/// The default relative tolerance: c^T M c is treated as zero below relTol times its
/// scale trace(M G^T Q^-1 G) (the largest c^T M c over the unit ball in Q^-1 metric, up
/// to a factor nu). 1e-20 means |M^(1/2) c| below 1e-10 of its scale: round-off level.
inline constexpr double kMuRelTol = 1e-20;

namespace feedback_detail {
/// The Cholesky factor of a symmetric positive definite N x N matrix into the lower triangle
/// of L (its strict upper triangle is left unwritten), column by column in plain loops for
/// compile-time N: Eigen's LLT runs its blocked code at these sizes, several times the
/// N^3 / 6 multiply-adds. Left-looking: column j is accumulated in locals from Q's column and
/// the finished columns k < j (the right-looking form loaded and stored every entry once per
/// k), each entry's subtractions in the order k = 0, 1, ... as before. False when Q is not
/// (numerically) positive definite.
template <int N>
bool cholesky(const Mat<N, N>& Q, Mat<N, N>& L) {
  // Unrolled (N is fixed): the loops' bounds depend on j, which otherwise keeps them scalar
  // with a loop test per multiply-add.
#pragma GCC unroll 16
  for (int j = 0; j < N; ++j) {
    double c[N];
#pragma GCC unroll 16
    for (int i = j; i < N; ++i) c[i] = Q(i, j);
#pragma GCC unroll 16
    for (int k = 0; k < j; ++k) {
      const double ljk = L(j, k);
#pragma GCC unroll 16
      for (int i = j; i < N; ++i) c[i] -= ljk * L(i, k);
    }
    if (!(c[j] > 0.0)) return false;
    const double d = std::sqrt(c[j]), inv = 1.0 / d;
    L(j, j) = d;
#pragma GCC unroll 16
    for (int i = j + 1; i < N; ++i) L(i, j) = c[i] * inv;
  }
  return true;
}

/// All N entries of x finite: x - x is 0 for a finite x, NaN otherwise. One pass without a
/// branch per entry (Eigen's allFinite() tests and branches entry by entry).
template <int N>
bool allFinite(const double* x) {
  bool ok = true;
  for (int i = 0; i < N; ++i) ok &= x[i] - x[i] == 0.0;
  return ok;
}

/// X = (L L^T)^-1 B in place (B holds X on return): forward then backward substitution,
/// skipping the exact zeros of the right-hand side (G is sparse).
template <int N, int K>
void choleskySolve(const Mat<N, N>& L, Mat<N, K>& B) {
  for (int c = 0; c < K; ++c) {
#pragma GCC unroll 16
    for (int k = 0; k < N; ++k) {
      if (B(k, c) == 0.0) continue;
      B(k, c) /= L(k, k);
      const double y = B(k, c);
#pragma GCC unroll 16
      for (int i = k + 1; i < N; ++i) B(i, c) -= y * L(i, k);
    }
  }
  // Backward over all K columns at once: their dependency chains (a sum and a division per
  // entry) interleave, so the columns no longer wait for each other (a few more
  // instructions, less time); each entry's sum in the order i = k + 1, ..., N - 1 as before.
#pragma GCC unroll 16
  for (int k = N - 1; k >= 0; --k) {
    double s[K];
    for (int c = 0; c < K; ++c) s[c] = B(k, c);
#pragma GCC unroll 16
    for (int i = k + 1; i < N; ++i) {
      const double l = L(i, k);
      for (int c = 0; c < K; ++c) s[c] -= l * B(i, c);
    }
    for (int c = 0; c < K; ++c) B(k, c) = s[c] / L(k, k);
  }
}
}  // namespace feedback_detail

/// Prepares the sample of tube time t. Returns false when Q is not positive definite.
template <int NX, int NU>
bool prepareFeedback(const Vec<NX>& q, const Mat<NX, NX>& Q, const Vec<NU>& ux,
                     const Mat<NU, NX>& K, const Mat<NX, NU>& G, FeedbackSample<NX, NU>& s,
                     double relTol = kMuRelTol) {
  Mat<NX, NX> L;
  if (!feedback_detail::cholesky<NX>(Q, L)) return false;
  Mat<NX, NU> QinvG = G;
  feedback_detail::choleskySolve<NX, NU>(L, QinvG);
  s.q = q;
  s.ux = ux;
  // M = K Q K^T = Y^T Y with Y = L^T K^T (triangular: half the multiply-adds of K Q, and M
  // exactly symmetric). Coefficient-based products: Eigen's GEMM costs more at these sizes.
  // All NU columns of Y at once (their sums interleave, each in the order k = i, ..., NX - 1).
  Mat<NX, NU> Y;
#pragma GCC unroll 16
  for (int i = 0; i < NX; ++i) {
    double y[NU] = {};
#pragma GCC unroll 16
    for (int k = i; k < NX; ++k) {
      const double l = L(k, i);
      for (int c = 0; c < NU; ++c) y[c] += l * K(c, k);
    }
    for (int c = 0; c < NU; ++c) Y(i, c) = y[c];
  }
  s.M = Y.transpose().lazyProduct(Y);
  s.GtQinv = QinvG.transpose();
  // trace(M G^T Q^-1 G) = sum_ij M_ij (G^T Q^-1 G)_ji.
  const Mat<NU, NU> S = G.transpose().lazyProduct(QinvG);
  s.zeroTol = relTol * s.M.cwiseProduct(S.transpose()).sum();
  return feedback_detail::allFinite<NU * NU>(s.M.data()) &&
         feedback_detail::allFinite<NU * NX>(s.GtQinv.data());
}

namespace feedback_detail {
/// u = u_x - M c / sqrt(c^T M c) (u holds u_x on entry), or u_x below the tolerance.
template <int NX, int NU>
MuStatus towardBoundary(const FeedbackSample<NX, NU>& s, const Vec<NU>& c, Vec<NU>& u) {
  const Vec<NU> Mc = s.M * c;
  const double cMc = c.dot(Mc);
  if (!(cMc > s.zeroTol)) return MuStatus::Centre;
  u.noalias() -= Mc / std::sqrt(cMc);
  return MuStatus::Boundary;
}
}  // namespace feedback_detail

/// Evaluates mu at state x into u.
template <int NX, int NU>
MuStatus mu(const FeedbackSample<NX, NU>& s, const Vec<NX>& x, Vec<NU>& u) {
  u = s.ux;
  if (!feedback_detail::allFinite<NX>(x.data())) return MuStatus::InvalidState;
  return feedback_detail::towardBoundary<NX, NU>(s, Vec<NU>(s.GtQinv * (x - s.q)), u);
}

/// mu for a state-dependent input gain (method section 11): c = G(x)^T Q^-1 (x - q) with
/// g = Q^-1 (x - q) and Gx = G(x) given; s's G^T Q^-1 (formed with G(q)) is not used.
template <int NX, int NU>
MuStatus muWithGain(const FeedbackSample<NX, NU>& s, const Vec<NX>& x, const Vec<NX>& g,
                    const Mat<NX, NU>& Gx, Vec<NU>& u) {
  u = s.ux;
  if (!feedback_detail::allFinite<NX>(x.data()) || !feedback_detail::allFinite<NX>(g.data()))
    return MuStatus::InvalidState;
  return feedback_detail::towardBoundary<NX, NU>(s, Vec<NU>(Gx.transpose() * g), u);
}

/// muWithGain() from the shape Q at the sample (one Cholesky factor per evaluation).
template <int NX, int NU>
MuStatus muWithGain(const FeedbackSample<NX, NU>& s, const Mat<NX, NX>& Q, const Vec<NX>& x,
                    const Mat<NX, NU>& Gx, Vec<NU>& u) {
  Mat<NX, NX> L;
  Vec<NX> g = x - s.q;
  if (!feedback_detail::cholesky<NX>(Q, L))
    g.setConstant(NAN);
  else
    feedback_detail::choleskySolve<NX, 1>(L, g);
  return muWithGain<NX, NU>(s, x, g, Gx, u);
}

}  // namespace tubempc
