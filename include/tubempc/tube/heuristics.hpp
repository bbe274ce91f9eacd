// Initial-guess heuristics for the tube controls (method section 4):
//   lambda = sqrt(trace Q) / sqrt(trace(B Q_w B^T))
//   kappa  = sqrt(trace Q) / sqrt(trace Omega(q, Q))          (capped where Omega = 0)
//   Kt     = G^T P_r,  A_hat^T P_r + P_r A_hat - P_r G G^T P_r + I = 0,
//            A_hat = A + (1/2)(1/kappa + 1/lambda) I     (Fix of method section 4: standard CARE)
//   alpha  = min_i min(hi_i - u_x,i, u_x,i - lo_i) / sqrt(Kt_i Q Kt_i^T),  K = alpha Kt
// Where the shift leaves A_hat unstabilisable (a slow mode G cannot move), lambda and kappa are
// raised first (stabilisableShift).
#pragma once
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "tubempc/model/system.hpp"
#include "tubempc/tube/riccati.hpp"

namespace tubempc {

struct HeuristicOptions {
  double lambdaMin = 0.1;     ///< lambda >= this (method section 8.4: 1/lambda must not explode)
  double lambdaMax = 1e3;     ///< lambda <= this
  double kappaMin = 0.1;      ///< kappa >= this
  double kappaMax = 1e3;      ///< kappa <= this (the cap where Omega vanishes)
  double alphaSafety = 0.99;  ///< alpha = this times the largest alpha that keeps (7)
  double alphaMax = 1.0;      ///< alpha <= this: never amplify the Riccati gain
  int alphaIterations = 40;   ///< fixed-point passes of the alpha search per interval
  int lambdaPasses = 2;       ///< passes that re-evaluate lambda, kappa at the interval end
  /// Where the shift leaves A_hat unstabilisable (stabilisableShift): the shift is lowered to
  /// this fraction of the largest one the CARE solves, found in this many bisections.
  double shiftSafety = 0.8;
  int shiftBisections = 30;
};

/// Cholesky succeeds (Q symmetric positive definite to working precision).
template <int NX>
bool isPositiveDefinite(const Mat<NX, NX>& Q) {
  if (!Q.allFinite()) return false;
  Eigen::LLT<Mat<NX, NX>> llt(Q);
  return llt.info() == Eigen::Success;
}

/// lambda of method section 4, clamped to [lambdaMin, lambdaMax].
template <int NX, int NW>
double heuristicLambda(const Mat<NX, NW>& B, const Mat<NW, NW>& Qw, const Mat<NX, NX>& Q,
                       const HeuristicOptions& o) {
  const double tw = (B * Qw * B.transpose()).trace();
  if (!(tw > 0.0)) return o.lambdaMax;  // no disturbance: the 1/lambda term is pure loss
  return std::clamp(std::sqrt(std::max(Q.trace(), 0.0) / tw), o.lambdaMin, o.lambdaMax);
}

/// kappa of method section 4, clamped to [kappaMin, kappaMax].
template <int NX>
double heuristicKappa(const Mat<NX, NX>& Omega, const Mat<NX, NX>& Q, const HeuristicOptions& o) {
  const double to = Omega.trace();
  if (!(to > 0.0)) return o.kappaMax;
  return std::clamp(std::sqrt(std::max(Q.trace(), 0.0) / to), o.kappaMin, o.kappaMax);
}

/// The unscaled Riccati gain Kt = G^T P_r for A_hat = A + shift I (Q = I, R = I).
template <int NX, int NU>
CareStatus riccatiGain(const Mat<NX, NX>& A, const Mat<NX, NU>& G, double shift, Mat<NU, NX>& Kt,
                       Mat<NX, NX>* P = nullptr) {
  const MatXX Ahat = A + shift * Mat<NX, NX>::Identity();
  const CareResult r = solveCare(Ahat, MatXX(G), MatXX::Identity(NX, NX), MatXX::Identity(NU, NU));
  if (r.status != CareStatus::Ok) return r.status;
  Kt = G.transpose() * r.P;
  if (P) *P = r.P;
  return CareStatus::Ok;
}

/// The shift (1/2)(1/kappa + 1/lambda) of A_hat.
inline double riccatiShift(double lambda, double kappa) {
  return 0.5 * (1.0 / kappa + 1.0 / lambda);
}

/// A mode that G cannot move (uncontrollable, stable at a rate r) leaves A_hat = A + shift I
/// stabilisable only while shift < r: above it the CARE has no stabilising solution, and the
/// tube grows along that mode. Where the heuristic shift is too large, this raises lambda and
/// kappa by one factor (the other alone where one reaches its cap) until the shift is
/// opt.shiftSafety of the largest shift the CARE still solves (found by bisection); any positive
/// multipliers give a valid tube (method section 2), and these are only the start guess (method
/// section 4). Kt is the Riccati gain at the final shift. Returns false when no shift does (A
/// itself is not stabilisable) or the caps stop it.
template <int NX, int NU>
bool stabilisableShift(const Mat<NX, NX>& A, const Mat<NX, NU>& G, const HeuristicOptions& opt,
                       double& lambda, double& kappa, Mat<NU, NX>& Kt) {
  const double shift = riccatiShift(lambda, kappa);
  if (riccatiGain<NX, NU>(A, G, shift, Kt) == CareStatus::Ok) return true;
  if (riccatiGain<NX, NU>(A, G, 0.0, Kt) != CareStatus::Ok) return false;
  double lo = 0.0, hi = shift;  // the CARE solves at lo, not at hi
  for (int it = 0; it < opt.shiftBisections; ++it) {
    const double mid = 0.5 * (lo + hi);
    (riccatiGain<NX, NU>(A, G, mid, Kt) == CareStatus::Ok ? lo : hi) = mid;
  }
  const double target = opt.shiftSafety * lo;
  if (!(target > 0.0)) return false;
  const double c = shift / target;
  lambda = std::min(lambda * c, opt.lambdaMax);
  kappa = std::min(kappa * c, opt.kappaMax);
  // Where one of them is at its cap, the other carries the rest of the reduction.
  if (riccatiShift(lambda, kappa) > target) {
    if (kappa >= opt.kappaMax && 2.0 * target > 1.0 / kappa)
      lambda = std::min(1.0 / (2.0 * target - 1.0 / kappa), opt.lambdaMax);
    else if (lambda >= opt.lambdaMax && 2.0 * target > 1.0 / lambda)
      kappa = std::min(1.0 / (2.0 * target - 1.0 / lambda), opt.kappaMax);
  }
  const double lowered = riccatiShift(lambda, kappa);
  return lowered <= target * (1.0 + 1e-12) &&
         riccatiGain<NX, NU>(A, G, lowered, Kt) == CareStatus::Ok;
}

/// The largest alpha with u_x +- alpha sqrt(Kt_i Q Kt_i^T) inside [lo, hi] (method (7)).
/// Zero when u_x touches a bound; +inf when Kt Q Kt^T vanishes.
template <int NX, int NU>
double maxAlpha(const InputBox<NU>& U, const Vec<NU>& ux, const Mat<NU, NX>& Kt,
                const Mat<NX, NX>& Q) {
  double a = INFINITY;
  for (int i = 0; i < NU; ++i) {
    const double margin = std::min(U.hi(i) - ux(i), ux(i) - U.lo(i));
    const double s = std::sqrt(std::max(0.0, Kt.row(i).dot(Q * Kt.row(i).transpose())));
    if (margin <= 0.0) return 0.0;
    if (s > 0.0) a = std::min(a, margin / s);
  }
  return a;
}

/// Largest violation of the tightened input bounds (7) for gain K and shape Q
/// (<= 0 when they hold): max_i max(u_x,i + r_i - hi_i, lo_i - u_x,i + r_i).
template <int NX, int NU>
double tightenedBoundViolation(const InputBox<NU>& U, const Vec<NU>& ux, const Mat<NU, NX>& K,
                               const Mat<NX, NX>& Q) {
  double v = -INFINITY;
  for (int i = 0; i < NU; ++i) {
    const double r = std::sqrt(std::max(0.0, K.row(i).dot(Q * K.row(i).transpose())));
    v = std::max({v, ux(i) + r - U.hi(i), U.lo(i) - ux(i) + r});
  }
  return v;
}

}  // namespace tubempc
