// `tubempc invariant` for any model (docs/invariant.md): the robust invariant set at task.xref
// with the model's bounder, its double-precision check, and the simulation from its boundary
// under adversarial disturbances, held in plain (dynamic-size) types so that a model's entry
// (scenario/model_registry.hpp) can return it. Set-up code: allocates.
#pragma once
#include "tubempc/core/timer.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/sim/invariant_sim.hpp"

namespace tubempc {

struct InvariantReport {
  InvariantStatus status = InvariantStatus::NotFound;
  VecX xref, uref;
  MatXX Q, K;
  double lambda = 0, kappa = 0, radius = 0, trace = INFINITY;
  double smallestTrace = INFINITY, scale = 1;  ///< InvariantSet's
  InvariantCheck check;
  int lmis = 0, verified = 0;
  InvariantMisses misses;      ///< why the candidates failed (a failed search's advice)
  double seconds = 0;          ///< the SDP search's wall time
  int simStarts = 0;           ///< boundary points simulated (0: no set to simulate)
  double simStep = 0;          ///< the simulation's step h [model time unit]
  InvariantSimResult sim;      ///< the simulation check at h
  InvariantSimResult simHalf;  ///< ... and at h / 2
  /// The excess max(0, ratio - 1) extrapolated to h -> 0 (Richardson, second order: the
  /// adversarial disturbance chatters on the boundary, an O(h^2) error), +inf when the excess
  /// does not shrink with h. <= a tolerance: the set holds in the simulation.
  double simExcess = INFINITY;
  /// The model's stored set (scenario/stored_invariant_set.hpp): "verified" when controllers of
  /// this scenario use it instead of the search, else why not.
  std::string storedSet;
};

/// The search with `grid` x `grid` (lambda, kappa) per radius, then `starts` boundary points
/// simulated for 7.5 intervals tube.dt (1.5 s for the quadrotor) at a step that resolves the
/// closed loop: tube.dt / 2000, or 0.02 / rho(A - G K_ref) where the gains are faster (the
/// SDP does not bound K_ref, and a set found with gains of 1e4 is invariant only under
/// feedback that fast), at least 7.5 tube.dt / 1e6; then again at half that step.
template <InputAffineModel M, class Bounder>
InvariantReport invariantReport(const ScenarioConfig& c, const M& m, const Bounder& b, int grid,
                                int starts) {
  InvariantReport r;
  Stopwatch sw;
  const InvariantSet<M::nx, M::nu> set = invariantSet(c, m, b, grid);
  r.seconds = sw.us() * 1e-6;
  r.status = set.status;
  r.xref = set.xref;
  r.uref = set.uref;
  r.Q = set.Q;
  r.K = set.K;
  r.lambda = set.lambda;
  r.kappa = set.kappa;
  r.radius = set.radius;
  r.trace = set.trace;
  r.smallestTrace = set.smallestTrace;
  r.scale = set.scale;
  r.check = set.check;
  r.lmis = set.lmis;
  r.verified = set.verified;
  r.misses = set.misses;
  shippedSetFor(c, m, b, r.storedSet);
  if (r.storedSet.empty()) r.storedSet = "verified";
  if (set.status != InvariantStatus::Ok) return r;
  InvariantSimOptions so;
  so.starts = starts;
  so.duration = 7.5 * c.tube.loop.dt;
  Mat<M::nx, M::nx> A;
  Mat<M::nx, M::nw> Bw;
  Mat<M::nx, M::nu> G;
  linearizeField(m, set.xref, set.uref, m.system().W.q, A, Bw, G);
  const double rho = (A - G * set.K).eigenvalues().cwiseAbs().maxCoeff();  // closed-loop rate
  so.step = std::max(std::min(c.tube.loop.dt / 2000, 0.02 / rho), so.duration / 1e6);
  r.simStep = so.step;
  so.hold = 0.05 * c.tube.loop.dt;
  r.simStarts = starts;
  r.sim = simulateInvariantSet(m, set, so);
  so.step /= 2;
  r.simHalf = simulateInvariantSet(m, set, so);
  const double e1 = std::max(0.0, r.sim.maxRatio - 1), e2 = std::max(0.0, r.simHalf.maxRatio - 1);
  if (std::isfinite(e1) && std::isfinite(e2) && e2 <= e1)
    r.simExcess = std::max(0.0, (4 * e2 - e1) / 3);
  return r;
}

}  // namespace tubempc
