// The tube check of `tubempc tube-check` for any model: the heuristic tube of method
// section 4 along an LQR centre path from x0 toward (x_ref, u_ref), clipped to a margin
// inside U so the tube feedback keeps room ((7)), then checked by Monte Carlo
// (sim/tube_check.hpp). (x_ref, u_ref) must be an equilibrium: f(x_ref, q_w) + G u_ref = 0.
#pragma once
#include <chrono>
#include <string>
#include <vector>

#include "tubempc/core/error.hpp"
#include "tubempc/sim/tube_check.hpp"
#include "tubempc/tube/heuristic_tube.hpp"
#include "tubempc/tube/riccati.hpp"

namespace tubempc {

struct LqrTubeCheck {
  double horizon = 0.6;       ///< tube horizon [model time unit]
  int intervals = 3;          ///< hold intervals (piecewise-constant tube controls)
  int steps = 3;              ///< RK4 steps per interval for the heuristic's tube
  double eps = 1e-4;          ///< Q(0) = eps I
  double centreMargin = 0.5;  ///< centre input kept this fraction of each half-range inside U
  HeuristicOptions heuristic;
  TubeCheckOptions check;

  /// Throws InvalidInput naming the offending field (the CLI's option names).
  void validate() const;
};

struct TubeCheckReport {
  std::string bounder;
  HeuristicStatus status = HeuristicStatus::Ok;
  std::vector<HeuristicInterval> intervals;
  std::vector<std::vector<double>> centreInputs;  ///< u_x per interval
  TubeCheckResult result;
  double seconds = 0;  ///< wall time of the Monte Carlo
};

/// Throws InvalidInput when the model has no LQR gain at (x_ref, u_ref).
template <class Dyn>
TubeCheckReport runLqrTubeCheck(const Dyn& dyn, const Vec<Dyn::nx>& x0, const Vec<Dyn::nx>& xref,
                                const Vec<Dyn::nu>& uref, const LqrTubeCheck& s) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu;
  const auto& model = dyn.model();
  const auto& sys = model.system();
  Mat<nx, nx> A;
  Mat<nx, Dyn::nw> B;
  Mat<nx, nu> G;
  linearizeField(model, xref, uref, sys.W.q, A, B, G);
  Mat<nu, nx> Klqr;
  if (riccatiGain<nx, nu>(A, G, 0.0, Klqr) != CareStatus::Ok)
    throw InvalidInput(std::string(model.kName) + ": no LQR gain at the reference");
  const Vec<nu> half = 0.5 * (sys.U.hi - sys.U.lo);
  const Vec<nu> lo = sys.U.lo + s.centreMargin * half, hi = sys.U.hi - s.centreMargin * half;
  auto centre = [&](int, const Vec<nx>& q) -> Vec<nu> {
    return (uref - Klqr * (q - xref)).cwiseMax(lo).cwiseMin(hi);
  };
  TubeCheckReport rep;
  rep.bounder = dyn.bounder().name();
  const double dt = s.horizon / s.intervals;
  const auto ht = buildHeuristicTube(dyn, x0, s.eps, s.intervals, dt, s.steps, centre, s.heuristic);
  rep.status = ht.status;
  rep.intervals = ht.info;
  if (ht.status != HeuristicStatus::Ok) return rep;
  for (const auto& v : ht.tube.v) {
    const Vec<nu> ux = v.template segment<nu>(Dyn::Layout::kUx);
    rep.centreInputs.emplace_back(ux.data(), ux.data() + nu);
  }
  const auto t0 = std::chrono::steady_clock::now();
  rep.result = runTubeCheck(dyn, ht.tube, s.check);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace tubempc
