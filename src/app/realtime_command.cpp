// `tubempc realtime`: the hierarchical controller on two threads in real time
// (control/realtime_loop.hpp, docs/realtime.md). The MPC thread runs the tube controller's
// high level every MPC period from the newest state (handed over by a seqlock together with
// the id of the tube the low level runs); its tube starts at the sample's start plus the
// latency bound tube.delay from an initial set that holds the state there (docs/handover.md),
// and is handed over at exactly that instant, or dropped (a deadline miss) when the
// computation overran it. The calling thread runs the fast loop every fine period: the
// feedback law of the active tube and a simulated plant with the scenario's disturbance,
// checked at every step (tube exits, constraint and input-bound violations).
#include <array>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <utility>

#include "tubempc/app/commands.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/config/load_scenario.hpp"
#include "tubempc/config/quadrotor_from_config.hpp"
#include "tubempc/control/realtime_loop.hpp"
#include "tubempc/control/seqlock.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/sim/closed_loop.hpp"
#include "tubempc/sim/quadrotor_instances.hpp"  // the shared instances

namespace tubempc::app {

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using Tube = PublishedTube<10, 3>;

// What the fast loop hands the MPC thread: the plant state at plant time t and the id of the
// tube it runs (copied bytewise by the seqlock).
struct State {
  std::array<double, 10> x;
  double t;
  std::uint64_t tube;
};

}  // namespace

int runRealtimeCommand(const RealtimeArgs& a, std::ostream& out) {
  if (!(a.duration > 0 && a.duration <= 600))
    throw InvalidInput("realtime: --duration must be in (0, 600] s (got " +
                       std::to_string(a.duration) + ")");
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  if (!(cfg.tube.loop.delay > 0))
    throw InvalidInput(
        "tube.delay: the real-time mode needs a latency bound > 0 (the hand-over instant after "
        "each sample's start; docs/realtime.md)");
  const Quadrotor m(quadrotorParams(cfg.model));
  const QuadrotorBounder bounder(m, QuadrotorBounder::parseForm(cfg.tube.bounder));
  const TubeOcp<Dyn> ocp(Dyn(m, bounder), tubeSettings(cfg, m));
  TubeController<Dyn> ctrl(ocp, tubeRtiOptions(), tubeControllerOptions(cfg));
  const VecX x0 = cfg.task.x0;
  const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, ceSettings(cfg, m)), x0, cfg.tube.loop.N);
  Tube initial = ctrl.makeBuffer();
  ctrl.initialise(x0, uc, &initial);

  RealtimeOptions ro;
  ro.finePeriod = cfg.sim.finePeriod;
  ro.mpcPeriod = cfg.tube.loop.period;
  ro.duration = a.duration;
  ro.latencyBound = cfg.tube.loop.delay;
  SeqLock<State> state;
  auto publishState = [&](const Vec<10>& x, double t, std::uint64_t id) {
    State st;
    Eigen::Map<Vec<10>>(st.x.data()) = x;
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
  int notPublished = 0, withoutActive = 0;  // samples whose hand-over set knew only U
  std::array<int, 5> byOutcome{};           // by TubeUpdate
  std::array<int, 6> byCause{};             // certification failures by CertifyStatus
  auto high = [&](double t, Tube& back) {
    const State s = state.load();
    const Tube* active = s.tube == shadow.id() ? &shadow : nullptr;
    if (!active) ++withoutActive;
    // The state was measured at s.t <= t (the fast loop's last step): the plant runs the active
    // tube from s.t to the hand-over instant t + bound, and the initial set must cover all of it.
    const double delay = t + ro.latencyBound - s.t;
    const TubeUpdate up =
        ctrl.update(s.t, VecX(Eigen::Map<const Vec<10>>(s.x.data())), {delay, active}, back);
    ++byOutcome[static_cast<std::size_t>(up)];
    if (up == TubeUpdate::CertificationFailed || up == TubeUpdate::RtiFailed)
      ++byCause[static_cast<std::size_t>(ctrl.certification().status)];
    if (up != TubeUpdate::Published) {
      ++notPublished;
      return false;
    }
    candidate = back;  // same capacity: copies, never allocates
    return true;
  };
  Vec<10> gq;
  auto guard = [&](double, const Tube& back) {
    const State s = state.load();
    if (!(back.ratio(s.t, Eigen::Map<const Vec<10>>(s.x.data()), gq) <= 1.0)) return false;
    std::swap(shadow, candidate);  // swaps the buffers' storage: no copy, no allocation
    return true;
  };

  // The low level's tube times are MPC-clock times: the tube published for t starts at t.
  const auto& sys = m.system();
  Vec<10> x = x0, g = Vec<10>::Zero();
  Vec<3> u;
  Tube::Sample scratch;
  const ClosedLoopOptions lo = [&] {
    ClosedLoopOptions o;
    o.disturbance = cfg.sim.disturbance;
    o.hold = cfg.sim.disturbanceHold;
    o.scale = cfg.sim.disturbanceScale;
    o.seed = cfg.sim.seed;
    return o;
  }();
  detail::DisturbanceSource<3> dist(sys.W, lo);
  const Mat<10, 3> B = detail::disturbanceMatrix(m, x0);
  RunResult res;  // the fast loop's checks, as in the simulated closed loop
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
    detail::checkTubeStep(m, front, t, x, u, cfg.sim.exitTol, g, res);
    publishState(x, simT, front.id());
  };
  const RealtimeReport r = runRealtime(ro, initial, high, low, guard);
  detail::constraintExcess(m, x, res);
  auto ms = [](const Percentiles& p) {
    return nlohmann::json{
        {"median", p.median * 1e-3}, {"p99", p.p99 * 1e-3}, {"max", p.max * 1e-3}};
  };
  const bool failed = res.tubeExits > 0 || res.maxExcess > 0 || res.inputViolations > 0;
  nlohmann::json why = nlohmann::json::object();
  for (int i = 1; i < 5; ++i) why[to_string(static_cast<TubeUpdate>(i))] = byOutcome[i];
  for (int i = 1; i < 6; ++i) why[to_string(static_cast<CertifyStatus>(i))] = byCause[i];
  const nlohmann::json j{{"duration_s", ro.duration},
                         {"fine_period_us", ro.finePeriod * 1e6},
                         {"mpc_period_s", ro.mpcPeriod},
                         {"latency_bound_s", ro.latencyBound},
                         {"disturbance", cfg.sim.disturbance},
                         {"disturbance_scale", cfg.sim.disturbanceScale},
                         {"fast_loop_hz", r.fastRateHz},
                         {"fast_steps", r.fastSteps},
                         {"fast_overruns", r.overruns},
                         {"jitter_us", percentileJson(r.periodJitterUs)},
                         {"mpc_updates", r.mpcUpdates},
                         {"mpc_latency_ms", ms(r.mpcLatencyUs)},
                         {"deadline_misses", r.deadlineMisses},
                         {"published", r.published},
                         {"not_published", notPublished},
                         {"not_published_by_reason", why},
                         {"handover_rejects", r.handoverRejects},
                         {"samples_without_active_tube", withoutActive},
                         {"mpc_overruns", r.mpcOverruns},
                         {"tube_exits", res.tubeExits},
                         {"max_tube_ratio", res.maxTubeRatio},
                         {"max_violation", res.maxExcess},
                         {"input_bound_violations", res.inputViolations},
                         {"tail_steps", res.tailSteps},
                         {"expired_steps", res.expiredSteps},
                         {"ok", !failed}};
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(4) << "fast loop: " << r.fastRateHz << " Hz (target "
        << 1.0 / ro.finePeriod << "), period jitter median " << r.periodJitterUs.median
        << " us, p99 " << r.periodJitterUs.p99 << ", max " << r.periodJitterUs.max << ", "
        << r.overruns << " overruns\nMPC: " << r.mpcUpdates << " samples, latency median "
        << r.mpcLatencyUs.median * 1e-3 << " ms, p99 " << r.mpcLatencyUs.p99 * 1e-3 << ", max "
        << r.mpcLatencyUs.max * 1e-3 << " (bound " << ro.latencyBound * 1e3 << " ms); "
        << r.published << " published, " << notPublished << " not published, " << r.deadlineMisses
        << " deadline misses, " << r.handoverRejects << " hand-over rejects\nplant ("
        << cfg.sim.disturbance << " disturbance): " << res.tubeExits
        << " tube exits (max (x-q)^T Q^-1 (x-q) " << res.maxTubeRatio << "), max constraint value "
        << res.maxExcess << ", " << res.inputViolations << " input-bound violations, "
        << res.tailSteps << " steps on a backup tail, " << res.expiredSteps << " expired\n"
        << (failed ? "FAILED: the tube guarantee was broken\n" : "ok\n");
  }
  return failed ? 1 : 0;
}

}  // namespace tubempc::app
