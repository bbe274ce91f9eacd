// Initial guess of the tube OCP (method section 4): along centre inputs u_x (e.g. the
// certainty-equivalent solution) build the heuristic tube, take its (lambda, kappa, K) as
// the references of the regularisation, solve the reduced problem over u_x alone with
// those values fixed, and return its controls: the start of the full problem.
#pragma once
#include <vector>

#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/ocp/tube_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"
#include "tubempc/tube/heuristic_tube.hpp"

namespace tubempc {

enum class TubeInitStatus { Ok, HeuristicFailed, ReducedProblemFailed };

inline const char* to_string(TubeInitStatus s) {
  switch (s) {
    case TubeInitStatus::Ok:
      return "ok";
    case TubeInitStatus::HeuristicFailed:
      return "heuristic tube failed";
    case TubeInitStatus::ReducedProblemFailed:
      return "reduced problem failed";
  }
  return "?";
}

template <class Dyn>
struct TubeInit {
  TubeInitStatus status = TubeInitStatus::Ok;
  std::string detail;
  std::vector<VecX> heuristic;  ///< heuristic controls per interval
  std::vector<VecX> reduced;    ///< controls after the reduced problem
  std::vector<HeuristicInterval> info;
  int reducedIterations = 0;
};

/// The centre inputs for the initial guess: certainty-equivalent SQP from xm (started at
/// u_ref), its first `intervals` controls. Empty if the SQP fails.
template <InputAffineModel M>
std::vector<VecX> ceCentreInputs(const CeOcp<M>& ce, const VecX& xm, int intervals,
                                 int sqpIterations = 50) {
  RtiSolver<CeOcp<M>> rti(ce);
  const std::vector<VecX> u(ce.dims().N, ce.settings().uref);
  if (!rti.setControls(xm, u) || rti.sqp(xm, sqpIterations) != RtiStatus::Ok) return {};
  const int n = std::min(intervals, ce.dims().N);
  return std::vector<VecX>(rti.controls().begin(), rti.controls().begin() + n);
}

/// Sets the references of `ocp` and returns the initial controls. Leaves ocp unfrozen.
/// The centre inputs are first clipped `centreMargin` of each half-range inside U: a
/// certainty-equivalent solution saturates its inputs, which leaves the tube no room for
/// feedback (alpha = 0 in (7)).
template <class Dyn>
TubeInit<Dyn> initialiseTube(TubeOcp<Dyn>& ocp, const VecX& xm,
                             const std::vector<VecX>& centreInputs, const RtiOptions& opt,
                             int reducedIterations, double centreMargin = 0.5,
                             const HeuristicOptions& hopt = {}) {
  TubeInit<Dyn> out;
  const auto& d = ocp.dims();
  constexpr int mu = Dyn::nu;
  const auto& U = ocp.tubeDynamics().model().system().U;
  const Vec<mu> half = 0.5 * (U.hi - U.lo);
  const Vec<mu> lo = U.lo + centreMargin * half, hi = U.hi - centreMargin * half;
  auto centre = [&](int k, const Vec<Dyn::nx>&) -> Vec<mu> {
    return Vec<mu>(centreInputs[k]).cwiseMax(lo).cwiseMin(hi);
  };
  const auto ht = buildHeuristicTube(ocp.tubeDynamics(), Vec<Dyn::nx>(xm), ocp.settings().eps, d.N,
                                     d.dt, d.steps, centre, hopt);
  if (ht.status != HeuristicStatus::Ok) {
    out.status = TubeInitStatus::HeuristicFailed;
    out.detail = to_string(ht.status);
    return out;
  }
  out.info = ht.info;
  for (int k = 0; k < d.N; ++k) {
    VecX v = ht.tube.v[k];
    // Keep the start inside the OCP's bounds (K is bounded by Kmax, method 8.4).
    v = v.cwiseMax(ocp.ulo(k)).cwiseMin(ocp.uhi(k));
    out.heuristic.push_back(v);
    ocp.setReference(k, v);
  }
  ocp.freezeToReferences(true);
  {
    RtiSolver<TubeOcp<Dyn>> rti(ocp, opt);
    if (!rti.setControls(xm, out.heuristic)) {
      ocp.freezeToReferences(false);
      out.status = TubeInitStatus::ReducedProblemFailed;
      out.detail = "heuristic controls leave the domain";
      return out;
    }
    const RtiStatus st = rti.sqp(xm, reducedIterations);
    out.reducedIterations = rti.iterations();
    ocp.freezeToReferences(false);
    if (st != RtiStatus::Ok) {
      out.status = TubeInitStatus::ReducedProblemFailed;
      out.detail = to_string(st);
      out.reduced = out.heuristic;
      return out;
    }
    out.reduced = rti.controls();
  }
  return out;
}

}  // namespace tubempc
