// `tubempc realtime`: the hierarchical controller on two threads in real time
// (control/realtime_loop.hpp). The MPC thread runs the tube controller's high level from the
// newest state (handed over by a seqlock) every MPC period; the calling thread runs the fast
// loop every fine period: the feedback law of the newest published tube, and a simulated
// plant advanced by one fine period with a disturbance uniform in W.
#include <array>
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/config/load_scenario.hpp"
#include "tubempc/config/quadrotor_from_config.hpp"
#include "tubempc/control/realtime_loop.hpp"
#include "tubempc/control/seqlock.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/sim/disturbance.hpp"
#include "tubempc/sim/plant.hpp"

namespace tubempc::app {

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using Tube = PublishedTube<10, 3>;

// The plant state as the seqlock copies it: bytewise.
struct State {
  std::array<double, 10> v;
};

}  // namespace

int runRealtimeCommand(const RealtimeArgs& a, std::ostream& out) {
  if (!(a.duration > 0 && a.duration <= 600))
    throw InvalidInput("realtime: --duration must be in (0, 600] s (got " +
                       std::to_string(a.duration) + ")");
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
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
  SeqLock<State> state;
  auto publishState = [&](const Vec<10>& x) {
    State st;
    Eigen::Map<Vec<10>>(st.v.data()) = x;
    state.store(st);
  };
  publishState(x0);
  int failures = 0;
  auto high = [&](double t, Tube& back) {
    const bool ok = ctrl.update(t, VecX(Eigen::Map<const Vec<10>>(state.load().v.data())), back) ==
                    TubeUpdate::Published;
    if (!ok) ++failures;
    return ok;
  };
  // The low level's tube times are MPC-clock times: the tube published at t starts at t.
  Vec<10> x = x0, g;
  Vec<3> u;
  Tube::Sample scratch;
  PiecewiseDisturbance<3> dist(m.system().W, DisturbanceKind::Uniform, cfg.sim.disturbanceHold,
                               cfg.sim.seed);
  double maxRatio = 0, maxX1 = -INFINITY, simT = 0;
  int inputViolations = 0;
  const auto& U = m.system().U;
  auto low = [&](double t, const Tube& front, bool) {
    front.feedback(t, x, u, scratch);
    if (((u - U.hi).array() > 1e-9).any() || ((U.lo - u).array() > 1e-9).any()) ++inputViolations;
    maxRatio = std::max(maxRatio, front.ratio(t, x, g));
    maxX1 = std::max(maxX1, x(0));
    // The plant follows the wall clock: a late step integrates the time it missed.
    while (simT < t + ro.finePeriod - 1e-12) {
      const double h = std::min(ro.finePeriod, t + ro.finePeriod - simT);
      plantStep(m, x, u, dist.at(simT), h);
      simT += h;
    }
    publishState(x);
  };
  const RealtimeReport r = runRealtime(ro, initial, high, low);
  const nlohmann::json j{{"fine_period_us", ro.finePeriod * 1e6},
                         {"mpc_period_s", ro.mpcPeriod},
                         {"duration_s", ro.duration},
                         {"fast_rate_hz", r.fastRateHz},
                         {"fast_steps", r.fastSteps},
                         {"period_jitter_us", percentileJson(r.periodJitterUs)},
                         {"fast_overruns", r.overruns},
                         {"mpc_latency_us", percentileJson(r.mpcLatencyUs)},
                         {"mpc_updates", r.mpcUpdates},
                         {"published", r.published},
                         {"not_published", failures},
                         {"mpc_overruns", r.mpcOverruns},
                         {"max_tube_ratio", maxRatio},
                         {"max_x1", maxX1},
                         {"input_bound_violations", inputViolations}};
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(4) << "fast loop: " << r.fastRateHz << " Hz (target "
        << 1.0 / ro.finePeriod << "), period jitter median " << r.periodJitterUs.median
        << " us, p99 " << r.periodJitterUs.p99 << ", max " << r.periodJitterUs.max << ", "
        << r.overruns << " overruns\nMPC: " << r.mpcUpdates << " samples, latency median "
        << r.mpcLatencyUs.median << " us, p99 " << r.mpcLatencyUs.p99 << ", " << r.published
        << " published, " << failures << " not published\nplant: max x1 " << maxX1
        << " m, max (x-q)^T Q^-1 (x-q) " << maxRatio << ", " << inputViolations
        << " input-bound violations\n";
  }
  return 0;
}

}  // namespace tubempc::app
