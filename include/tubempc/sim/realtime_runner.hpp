// The real-time mode (sim/realtime_run.hpp) for any model and bounder: the body every model's
// entry instantiates. The MPC thread runs the tube controller's high level every MPC period
// from the newest state (handed over by a seqlock together with the id of the tube the low
// level runs); its tube starts at the sample's start plus the latency bound tube.delay from an
// initial set that holds the state there (docs/handover.md), and is handed over at exactly that
// instant, or dropped (a deadline miss) when the computation overran it. The calling thread
// runs the fast loop every fine period: the feedback law of the active tube and a simulated
// plant with the scenario's disturbance, checked at every step (tube exits, constraint and
// input-bound violations).
#pragma once
#include <array>
#include <cstdint>
#include <utility>

#include "tubempc/control/seqlock.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/sim/realtime_run.hpp"

namespace tubempc {

/// Throws InvalidInput for tube.delay <= 0 (the real-time mode needs a latency bound).
template <InputAffineModel M, class Bounder>
RealtimeOutcome runRealtimeWith(const M& m, const Bounder& bounder, const ScenarioConfig& cfg,
                                const RealtimeRun& run) {
  using Dyn = TubeDynamics<M, Bounder>;
  constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  using Tube = PublishedTube<nx, nu>;
  if (!(cfg.tube.loop.delay > 0))
    throw InvalidInput(
        "tube.delay: the real-time mode needs a latency bound > 0 (the hand-over instant after "
        "each sample's start; docs/realtime.md)");
  const TubeOcp<Dyn> ocp(Dyn(m, bounder), tubeSettings(cfg, m, bounder));
  TubeController<Dyn> ctrl(ocp, tubeRtiOptions(), tubeControllerOptions(cfg));
  const VecX x0 = cfg.task.x0;
  const auto uc = ceCentreInputs(CeOcp<M>(m, ceSettings(cfg, m)), x0, cfg.tube.loop.N);
  Tube initial = ctrl.makeBuffer();
  ctrl.initialise(x0, uc, &initial);

  RealtimeOutcome res;
  RealtimeOptions& ro = res.options;
  ro.finePeriod = cfg.sim.finePeriod;
  ro.mpcPeriod = cfg.tube.loop.period;
  ro.duration = run.duration;
  ro.latencyBound = cfg.tube.loop.delay;
  ro.maxHold = cfg.sim.maxHold;
  ro.scheduling = run.scheduling;
  // What the fast loop hands the MPC thread: the plant state at plant time t and the id of the
  // tube it runs (copied bytewise by the seqlock).
  struct State {
    std::array<double, nx> x;
    double t;
    std::uint64_t tube;
  };
  SeqLock<State> state;
  auto publishState = [&](const Vec<nx>& x, double t, std::uint64_t id) {
    State st;
    Eigen::Map<Vec<nx>>(st.x.data()) = x;
    st.t = t;
    st.tube = id;
    state.store(st);
  };
  publishState(x0, 0.0, initial.id());

  // The MPC thread keeps a copy of the tube it handed over last (`shadow`) and of the one it is
  // handing over (`candidate`, swapped in when the guard accepts it): when the low level
  // reports that it runs the shadow, the hand-over set may use it (its input envelope, its
  // cross-section); otherwise only the input box U is known.
  Tube shadow = initial, candidate = initial;
  VecX measured(nx);  // sized here: the MPC thread allocates nothing after the start
  auto high = [&](double t, Tube& back) {
    const State s = state.load();
    measured = Eigen::Map<const Vec<nx>>(s.x.data());
    const Tube* active = s.tube == shadow.id() ? &shadow : nullptr;
    if (!active) ++res.withoutActive;
    // The state was measured at s.t <= t (the fast loop's last step): the plant runs the active
    // tube from s.t to the hand-over instant t + bound, and the initial set must cover all of it.
    const double delay = t + ro.latencyBound - s.t;
    const TubeUpdate up = ctrl.update(s.t, measured, {delay, active}, back);
    ++res.byOutcome[static_cast<std::size_t>(up)];
    if (up == TubeUpdate::CertificationFailed || up == TubeUpdate::RtiFailed)
      ++res.byCause[static_cast<std::size_t>(ctrl.certification().status)];
    if (up != TubeUpdate::Published) {
      ++res.notPublished;
      return false;
    }
    candidate = back;  // same capacity: copies, never allocates
    return true;
  };
  Vec<nx> gq;
  auto guard = [&](double, const Tube& back) {
    const State s = state.load();
    if (!(back.ratio(s.t, Eigen::Map<const Vec<nx>>(s.x.data()), gq) <= 1.0)) return false;
    std::swap(shadow, candidate);  // swaps the buffers' storage: no copy, no allocation
    return true;
  };

  // The low level's tube times are MPC-clock times: the tube published for t starts at t.
  Vec<nx> x = Vec<nx>(x0), g = Vec<nx>::Zero();
  Vec<nu> u;
  typename Tube::Sample scratch;
  ClosedLoopOptions lo;
  lo.disturbance = cfg.sim.disturbance;
  lo.hold = cfg.sim.disturbanceHold;
  lo.scale = cfg.sim.disturbanceScale;
  lo.seed = cfg.sim.seed;
  detail::DisturbanceSource<nw> dist(m.system().W, lo);
  const Mat<nx, nw> B = detail::disturbanceMatrix(m, x0);
  double simT = 0;
  // A sampled plant: between two fast steps it runs under the input of the earlier one (a
  // zero-order hold), so a late step finds the plant where the wall clock has taken it, and
  // the checks compare the state at t with the tube at t.
  initial.feedback(0.0, x, u, scratch);
  auto low = [&](double t, const Tube& front, bool) {
    while (simT < t - 1e-12) {
      const double h = std::min(ro.finePeriod, t - simT);
      plantStep(m, x, u, dist.at(simT, B, g), h);
      simT += h;
    }
    front.feedback(t, x, u, scratch);
    detail::checkTubeStep(m, front, t, x, u, cfg.sim.exitTol, g, res.plant);
    publishState(x, simT, front.id());
  };
  // The checks' per-constraint maxima start at x0 (and are sized here, not in the fast loop).
  detail::constraintExcess(m, x, res.plant);
  res.loop = runRealtime(ro, initial, high, low, guard);
  detail::constraintExcess(m, x, res.plant);
  return res;
}

}  // namespace tubempc
