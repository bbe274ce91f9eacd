// The closed-loop tests' world (tests/sim/closed_loop_test.cpp, tests/control/zero_order_test.cpp):
// a scenario of the quadrotor (the default unless given), its tube OCP and controller options,
// the controller's start from x0 with its certified initial tube, and closed-loop options of
// the scenario's own sim settings. Computed once per test suite.
#pragma once
#include <cstdint>
#include <utility>

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/sim/closed_loop.hpp"

namespace tubempc::testing {

struct QuadrotorLoop {
  using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
  using Tube = PublishedTube<Dyn::nx, Dyn::nu>;

  ScenarioConfig cfg;
  Quadrotor m{quadrotorParams(cfg.model)};
  QuadrotorBounder b{m};
  TubeOcp<Dyn> ocp{Dyn(m, b), tubeSettings(cfg, m)};
  TubeControllerOptions topt = tubeControllerOptions(cfg);
  TubeStart st;
  Tube initial;

  explicit QuadrotorLoop(ScenarioConfig c = defaultScenario()) : cfg(std::move(c)) {
    const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, ceSettings(cfg, m)), cfg.task.x0, 3);
    TubeController<Dyn> c0(ocp, tubeRtiOptions(), topt);
    initial = c0.makeBuffer();
    st = c0.initialise(cfg.task.x0, uc, &initial);
  }
  /// One closed loop of a fresh controller started from st.
  RunResult run(const ClosedLoopOptions& o) const {
    TubeController<Dyn> c(ocp, tubeRtiOptions(), topt);
    c.start(st);
    return runTubeLoop(c, initial, cfg.task.x0, cfg.task.xref,
                       {cfg.tube.loop.period, cfg.tube.loop.delay}, o);
  }
  /// The scenario's duration, fine period and hold, the given disturbance and seed, the
  /// position error.
  ClosedLoopOptions options(SimDisturbance disturbance, std::uint64_t seed = 1) const {
    ClosedLoopOptions o;
    o.duration = cfg.sim.duration;
    o.finePeriod = cfg.sim.finePeriod;
    o.disturbance = disturbance;
    o.hold = cfg.sim.disturbanceHold;
    o.seed = seed;
    o.errorWeight = cfg.task.Pdiag;
    return o;
  }
};

}  // namespace tubempc::testing
