// The suboptimal initial tube of method section 4: along a centre path driven by given
// centre inputs u_x, choose (lambda, kappa, K = alpha Kt) interval by interval with the
// heuristics, and integrate the tube ODE. alpha is found so that the tightened input
// bounds (7) hold at every RK4 node of the interval (the Fix of method section 2), i.e.
// with the largest Q of the interval, times a safety factor below 1.
#pragma once
#include <string>
#include <type_traits>
#include <vector>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/tube/heuristics.hpp"
#include "tubempc/tube/tube_trajectory.hpp"

namespace tubempc {

enum class HeuristicStatus { Ok, BounderInvalid, RiccatiFailed, NoInputMargin, AlphaNotFound };

inline const char* to_string(HeuristicStatus s) {
  switch (s) {
    case HeuristicStatus::Ok:
      return "ok";
    case HeuristicStatus::BounderInvalid:
      return "bounder outside its domain";
    case HeuristicStatus::RiccatiFailed:
      return "Riccati equation has no stabilising solution";
    case HeuristicStatus::NoInputMargin:
      return "centre input touches an input bound";
    case HeuristicStatus::AlphaNotFound:
      return "no gain scaling keeps the tightened bounds (7)";
  }
  return "?";
}

/// What the heuristic chose on one interval, for reports and tests.
struct HeuristicInterval {
  double lambda = 0, kappa = 0, alpha = 0;
  bool hurwitzUnscaled = false;  ///< A_hat - G Kt Hurwitz (Riccati guarantee)
  bool hurwitzScaled = false;    ///< A_hat - G alpha Kt Hurwitz (not guaranteed, alpha < 1/2)
  double worstViolation7 = 0;    ///< max over the interval's nodes of the (7) violation (<= 0)
};

template <class Dyn>
struct HeuristicTube {
  HeuristicStatus status = HeuristicStatus::Ok;
  int failedInterval = -1;
  TubeTrajectory<Dyn> tube;
  std::vector<HeuristicInterval> info;
};

/// Builds the heuristic tube from (x0, eps I) over `intervals` holds of length dt with
/// `steps` RK4 steps each. centreInput(k, q_k) returns u_x for interval k given the centre
/// at its start (a fixed sequence, or a policy).
template <class Dyn, class CentreInput>
HeuristicTube<Dyn> buildHeuristicTube(const Dyn& dyn, const Vec<Dyn::nx>& x0, double eps,
                                      int intervals, double dt, int steps,
                                      const CentreInput& centreInput,
                                      const HeuristicOptions& opt = {}) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu, nw = Dyn::nw;
  using Layout = typename Dyn::Layout;
  const auto& sys = dyn.model().system();
  HeuristicTube<Dyn> out;
  auto& tr = out.tube;
  tr.dt = dt;
  tr.steps = steps;
  tr.z.assign(intervals * steps + 1, Vec<Dyn::nz>::Zero());
  tr.v.assign(intervals, Vec<Dyn::nv>::Zero());
  tr.z[0] = Layout::packState(x0, (eps * Mat<nx, nx>::Identity()).eval());
  const double h = dt / steps;
  auto fail = [&](HeuristicStatus s, int k) {
    out.status = s;
    out.failedInterval = k;
    return out;
  };

  Mat<nu, nx> Kprev = Mat<nu, nx>::Zero();
  for (int k = 0; k < intervals; ++k) {
    Vec<Dyn::nz>* nodes = &tr.z[k * steps];
    const Vec<nx> q0 = tr.q(k * steps);
    const Vec<nu> ux = centreInput(k, q0);
    Mat<nx, nx> A;  // with a G(x): A_u of method section 11
    Mat<nx, nw> B;
    Mat<nx, nu> G;  // G(q0)
    linearizeField(dyn.model(), q0, ux, sys.W.q, A, B, G);
    HeuristicInterval hi;
    Mat<nu, nx> Kt;
    // Evaluate lambda and kappa first at the interval start, then (lambdaPasses times) at
    // its end, the largest Q of the interval, from the previous pass.
    Mat<nx, nx> Qeval = tr.Q(k * steps);
    double alpha = 0.0;
    for (int pass = 0; pass <= opt.lambdaPasses; ++pass) {
      Mat<nx, nx> Om;
      // A G(x) bounder reads K too: the previous pass's (or interval's) gain.
      if (!dyn.template bound<double>(tr.q(k * steps + (pass ? steps : 0)), Qeval, ux, Kprev, Om))
        return fail(HeuristicStatus::BounderInvalid, k);
      hi.lambda = heuristicLambda<nx, nw>(B, sys.W.Q, Qeval, opt);
      hi.kappa = heuristicKappa<nx>(Om, Qeval, opt);
      if (!stabilisableShift<nx, nu>(A, G, opt, hi.lambda, hi.kappa, Kt))
        return fail(HeuristicStatus::RiccatiFailed, k);
      const double shift = riccatiShift(hi.lambda, hi.kappa);
      const Mat<nx, nx> Ahat = A + shift * Mat<nx, nx>::Identity();
      hi.hurwitzUnscaled = isHurwitz(Ahat - G * Kt);

      // alpha: fixed point of "largest alpha keeping (7) at every node of the interval",
      // capped at alphaMax (large gains make the coarse RK4 of the Q equation unstable,
      // method section 8.4) and halved whenever the integration breaks down.
      alpha = std::min(opt.alphaMax, opt.alphaSafety * maxAlpha<nx, nu>(sys.U, ux, Kt, Qeval));
      if (!(alpha > 0.0)) return fail(HeuristicStatus::NoInputMargin, k);
      bool ok = false;
      for (int it = 0; it < opt.alphaIterations && !ok; ++it) {
        const Vec<Dyn::nv> v = Layout::packControls(hi.lambda, hi.kappa, ux, (alpha * Kt).eval());
        double amax = INFINITY;
        if (integrateInterval(dyn, nodes[0], v, h, steps, nodes)) {
          for (int s = 0; s <= steps; ++s) {
            const Mat<nx, nx> Qs = tr.Q(k * steps + s);
            amax =
                isPositiveDefinite(Qs) ? std::min(amax, maxAlpha<nx, nu>(sys.U, ux, Kt, Qs)) : 0.0;
          }
        } else {
          amax = 0.0;
        }
        if (alpha <= amax) {
          ok = true;
        } else {
          alpha = amax > 0.0 ? opt.alphaSafety * amax : 0.5 * alpha;
        }
      }
      if (!ok) return fail(HeuristicStatus::AlphaNotFound, k);
      Qeval = tr.Q(k * steps + steps);
      Kprev = alpha * Kt;
    }
    hi.alpha = alpha;
    const Mat<nu, nx> K = alpha * Kt;
    hi.hurwitzScaled =
        isHurwitz(A + riccatiShift(hi.lambda, hi.kappa) * Mat<nx, nx>::Identity() - G * K);
    tr.v[k] = Layout::packControls(hi.lambda, hi.kappa, ux, K);
    hi.worstViolation7 = -INFINITY;
    for (int s = 0; s <= steps; ++s)
      hi.worstViolation7 = std::max(
          hi.worstViolation7, tightenedBoundViolation<nx, nu>(sys.U, ux, K, tr.Q(k * steps + s)));
    out.info.push_back(hi);
  }
  return out;
}

}  // namespace tubempc
