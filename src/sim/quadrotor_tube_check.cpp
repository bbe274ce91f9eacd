#include "tubempc/sim/quadrotor_tube_check.hpp"

#include <chrono>

#include "tubempc/core/error.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/model/quadrotor_task.hpp"

namespace tubempc {

void TubeCheckScenario::validate() const {
  QuadrotorBounder::parseForm(bounder);
  auto positive = [](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0.0))
      throw InvalidInput(std::string(name) + " must be a positive number");
  };
  positive(horizon, "horizon");
  positive(eps, "eps");
  positive(check.fineStep, "fine-step");
  positive(check.disturbanceHold, "disturbance-hold");
  if (!(check.disturbanceScale >= 0.0 && std::isfinite(check.disturbanceScale)))
    throw InvalidInput("disturbance-scale must be a non-negative number");
  if (intervals < 1) throw InvalidInput("intervals must be >= 1");
  if (steps < 1) throw InvalidInput("steps must be >= 1");
  if (check.runs < 1) throw InvalidInput("runs must be >= 1");
  if (check.jobs < 1) throw InvalidInput("jobs must be >= 1");
  if (!(centreMargin >= 0.0 && centreMargin < 1.0))
    throw InvalidInput("centre-margin must be in [0, 1)");
  if (check.fineStep > horizon / intervals)
    throw InvalidInput("fine-step must not exceed the hold interval");
  // Bounds on what sizes loops and memory (as for `tubempc run`, docs/config.md).
  if (check.disturbanceHold < check.fineStep)
    throw InvalidInput("disturbance-hold must be >= fine-step");
  if (intervals > 1000 || steps > 1000) throw InvalidInput("intervals and steps must be <= 1000");
  if (!(horizon / check.fineStep <= 1e8)) throw InvalidInput("horizon / fine-step must be <= 1e8");
  if (check.runs > 1000000 || check.jobs > 256)
    throw InvalidInput("runs must be <= 1000000 and jobs <= 256");
}

TubeCheckReport runQuadrotorTubeCheck(const TubeCheckScenario& s) {
  s.validate();
  const Quadrotor model;
  const QuadrotorTask task;
  const QuadrotorBounder bounder(model, QuadrotorBounder::parseForm(s.bounder));
  using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
  const Dyn dyn(model, bounder);
  const auto& sys = model.system();

  // Centre path: LQR toward x_ref from the hover linearisation, clipped to a margin
  // inside U so the tube feedback keeps room (method (7)).
  Mat<10, 10> A;
  Mat<10, 3> B;
  linearize(model, task.xref, sys.W.q, A, B);
  Mat<3, 10> Klqr;
  if (riccatiGain<10, 3>(A, sys.G, 0.0, Klqr) != CareStatus::Ok)
    throw InvalidInput("quadrotor: no LQR gain at the hover point");
  const Vec<3> half = 0.5 * (sys.U.hi - sys.U.lo);
  const Vec<3> lo = sys.U.lo + s.centreMargin * half, hi = sys.U.hi - s.centreMargin * half;
  const Vec<3> uh = model.hoverInput();
  auto centre = [&](int, const Vec<10>& q) -> Vec<3> {
    return (uh - Klqr * (q - task.xref)).cwiseMax(lo).cwiseMin(hi);
  };

  TubeCheckReport rep;
  rep.bounder = bounder.name();
  const double dt = s.horizon / s.intervals;
  const auto ht =
      buildHeuristicTube(dyn, task.x0, s.eps, s.intervals, dt, s.steps, centre, s.heuristic);
  rep.status = ht.status;
  rep.intervals = ht.info;
  if (ht.status != HeuristicStatus::Ok) return rep;
  for (const auto& v : ht.tube.v) {
    const Vec<3> ux = v.segment<3>(Dyn::Layout::kUx);
    rep.centreInputs.push_back({ux(0), ux(1), ux(2)});
  }
  const auto t0 = std::chrono::steady_clock::now();
  rep.result = runTubeCheck(dyn, ht.tube, s.check);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace tubempc
